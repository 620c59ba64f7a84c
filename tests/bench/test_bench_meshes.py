"""Which meshes data= names, and how they are named."""

import pytest

from lightsq.bench.meshes import MESH_SUFFIXES, DataError, find_meshes, mesh_path, slug


@pytest.fixture
def tree(tmp_path):
    for rel in ("a/x.ply", "a/sub/y.OBJ", "b/z.glb", "b/reference/r.glb", "a/notes.txt", "c/readme.md"):
        p = tmp_path / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x")
    return tmp_path


def _names(entries):
    return [e.name for e in entries]


def test_a_folder_is_searched_recursively_for_mesh_files(tree):
    assert _names(find_meshes("a", base=tree)) == ["sub/y.OBJ", "x.ply"]
    assert _names(find_meshes(str(tree))) == ["a/sub/y.OBJ", "a/x.ply", "b/reference/r.glb", "b/z.glb"]


def test_globs_lists_files_and_exclude(tree):
    assert _names(find_meshes("*/*.glb", base=tree)) == ["b/z.glb"]
    assert _names(find_meshes("**/*.glb", base=tree)) == ["b/reference/r.glb", "b/z.glb"]
    assert _names(find_meshes(["a", "b"], base=tree, exclude=["b/reference/*"])) == [
        "a/sub/y.OBJ", "a/x.ply", "b/z.glb"]
    only = find_meshes("b/z.glb", base=tree)
    assert _names(only) == ["z.glb"] and only[0].path == (tree / "b/z.glb").resolve()
    assert mesh_path(["a", "b"], "b/z.glb", base=tree) == (tree / "b/z.glb").resolve()


def test_nothing_to_run_names_what_was_looked_at(tree):
    with pytest.raises(DataError, match="no such file or folder"):
        find_meshes("missing", base=tree)
    with pytest.raises(DataError, match="no mesh files"):
        find_meshes("c", base=tree)
    with pytest.raises(DataError, match="data= is not set"):
        find_meshes(None)


def test_slug_is_a_folder_name():
    assert slug("classic/teapot.obj") == "classic__teapot.obj"
    assert slug("a b/c'd.ply") == "a_b__c_d.ply"


def test_suffixes_match_what_lightsq_reads():
    from lightsq.io.mesh import SUPPORTED

    assert MESH_SUFFIXES == SUPPORTED
