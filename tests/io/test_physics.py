"""physics/: the MJCF loads and simulates in MuJoCo, the URDF parses and names its meshes."""

import json
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from lightsq import app
from lightsq.api import load_config
from lightsq.geometry import superquadric as sq
from lightsq.io.physics import body_mass, write_physics
from lightsq.primitives import Abstraction, Frame, Primitive

DENSITY = 500.0


def _table() -> Abstraction:
    """A flat top on two legs, in a frame that is neither centred nor unit-scaled."""
    tilt = np.array([[1, 0, 0], [0, np.cos(0.3), -np.sin(0.3)], [0, np.sin(0.3), np.cos(0.3)]])
    prims = (Primitive.make(0, (0.2, 0.2), (0.8, 0.5, 0.08), np.eye(3), (0, 0, 0.4)),
             Primitive.make(1, (1.0, 0.5), (0.08, 0.08, 0.35), np.eye(3), (-0.6, 0, 0)),
             Primitive.make(2, (0.8, 1.0), (0.08, 0.08, 0.35), tilt, (0.6, 0, 0)))
    return Abstraction(Frame((10.0, -4.0, 2.0), 0.5), prims)


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    folder = tmp_path_factory.mktemp("physics") / "physics"
    return folder, write_physics(folder, _table(), DENSITY, name="my table")


def test_mass_is_density_times_the_primitives_volumes_in_input_units():
    table = _table()
    volume = sum(sq.volume(p.eps, table.frame.scale * p.a) for p in table.primitives)
    body = body_mass(table, DENSITY)
    assert body.mass == pytest.approx(DENSITY * volume)
    assert body.center[0] == pytest.approx(10.0, abs=0.05)   # the input's coordinates
    assert np.all(np.linalg.eigvalsh(body.inertia) > 0)


def test_urdf_parses_and_its_meshes_exist(model):
    folder, paths = model
    robot = ET.parse(paths["urdf"]).getroot()
    assert robot.tag == "robot" and robot.get("name") == "my_table"
    (link,) = robot.findall("link")
    assert float(link.find("inertial/mass").get("value")) == pytest.approx(body_mass(_table(), DENSITY).mass)
    files = [m.get("filename") for m in link.iter("mesh")]
    assert len(link.findall("collision")) == 3 and len(files) == 6
    for name in files:
        assert (folder / name).is_file(), name


def test_mjcf_drops_onto_a_plane_and_comes_to_rest(model):
    folder, paths = model
    spec = mujoco.MjSpec.from_file(str(paths["mjcf"]))
    lowest = min(float(np.loadtxt(f, usecols=(1, 2, 3), comments="f")[:, 2].min())
                 for f in (folder / "meshes").glob("*.obj"))
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20, 20, 0.1],
                            pos=[10, -4, lowest - 0.3])
    m = spec.compile()
    d = mujoco.MjData(m)
    assert m.nbody == 2 and m.ngeom == 4 and m.body_mass[1] == pytest.approx(
        body_mass(_table(), DENSITY).mass, rel=1e-6)
    heights = []
    for _ in range(int(4.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
        heights.append(d.qpos[2])
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert min(heights) < -0.2                      # it fell ...
    assert np.linalg.norm(d.qvel) < 1e-2            # ... and came to rest
    assert d.qpos[2] > -0.3 - 0.05                  # on the plane, not through it


def test_physics_true_writes_the_models_into_the_run_folder(tmp_path):
    cfg = load_config("carve", ["cache.enabled=false", "stage.voxelize.resolution=24",
                                "preview=false"], physics=True, physics__density=DENSITY)
    job = app.run_job(cfg, tmp_path / "run")
    folder = tmp_path / "run" / "physics"
    meshes = sorted(p.name for p in (folder / "meshes").glob("*.obj"))
    assert meshes == sorted(f"p{p.id}.obj" for p in job.abstraction.primitives)
    model = mujoco.MjModel.from_xml_path(str(folder / "model.xml"))
    assert model.ngeom == len(meshes)
    assert model.body_mass[1] == pytest.approx(body_mass(job.abstraction, DENSITY).mass, rel=1e-6)
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["N"] == len(meshes)


def test_a_turned_frame_turns_the_body_with_it():
    table = _table()
    Q = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # canonical axes in input coords
    turned = Abstraction(Frame(table.frame.center, table.frame.scale, tuple(map(tuple, Q))), table.primitives)
    plain, body = body_mass(table, DENSITY), body_mass(turned, DENSITY)
    assert body.mass == pytest.approx(plain.mass)
    c = np.asarray(table.frame.center)
    np.testing.assert_allclose(body.center, c + Q @ (plain.center - c), atol=1e-9)
    np.testing.assert_allclose(body.inertia, Q @ plain.inertia @ Q.T, atol=1e-9)
