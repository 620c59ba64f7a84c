"""``contact_sheet.png``: one row per mesh, ``input | each pipeline's primitives``.

Made from the jobs' ``preview.png`` files (rendered by :mod:`lightsq.io.render` in each
job, in parallel): a preview is two square panels, ``input | primitives``, from one
camera, so the input cell is the left half of any of the mesh's previews and each
pipeline's cell the right half of its own. A failed job shows its reason; a job without a
preview (no renderer) says so.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from pathlib import Path

CELL = 256  # the default preview panel: cells are pasted unscaled
_HEADER = 28
_GREY = (236, 236, 236)
_INK = (60, 60, 60)


def _halves(preview: Path):
    from PIL import Image

    with Image.open(preview) as im:
        im = im.convert("RGB")
        w, h = im.size
        return im.crop((0, 0, w // 2, h)), im.crop((w // 2, 0, w, h))


def _note(text: str, cell: int):
    from PIL import Image, ImageDraw

    im = Image.new("RGB", (cell, cell), _GREY)
    ImageDraw.Draw(im).multiline_text((8, 8), "\n".join(textwrap.wrap(text, 28)[:9]), fill=_INK)
    return im


def _fit(im, cell: int):
    return im if im.size == (cell, cell) else im.resize((cell, cell))


def write_contact_sheet(path: Path, out_dir: Path, rows: Sequence[dict], pipelines: Sequence[str],
                        cell: int = CELL) -> Path | None:
    """Compose the sheet from the rows' previews; ``None`` when there is no row."""
    from PIL import Image, ImageDraw

    meshes = sorted({r["mesh"] for r in rows})
    if not meshes:
        return None
    by_key = {(r["mesh"], r["pipeline"]): r for r in rows}
    columns = ["input", *pipelines]
    sheet = Image.new("RGB", (cell * len(columns), _HEADER + cell * len(meshes)), "white")
    draw = ImageDraw.Draw(sheet)
    for j, title in enumerate(columns):
        draw.text((j * cell + 8, 8), title, fill=_INK)
    for i, mesh in enumerate(meshes):
        y = _HEADER + i * cell
        input_cell = None
        for j, pipe in enumerate(pipelines, start=1):
            row = by_key.get((mesh, pipe))
            preview = out_dir / row["run_dir"] / "preview.png" if row and row.get("run_dir") else None
            if row is None:
                im = _note("not run", cell)
            elif row.get("status") != "ok":
                im = _note(f"{pipe} failed: {row.get('reason') or ''}", cell)
            elif preview is None or not preview.is_file():
                im = _note(f"{pipe}: no preview (renderer unavailable?)", cell)
            else:
                left, right = _halves(preview)
                input_cell = input_cell or left
                im = right
            sheet.paste(_fit(im, cell), (j * cell, y))
        sheet.paste(_fit(input_cell or _note(f"{mesh}: no preview", cell), cell), (0, y))
    tmp = path.with_name(path.name + ".tmp.png")
    sheet.save(tmp)
    tmp.replace(path)
    return path
