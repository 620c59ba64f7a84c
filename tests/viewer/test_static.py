"""The page's files: vendored three.js is complete and recorded, nothing comes from the network."""

from __future__ import annotations

import json
import re
from pathlib import Path

from lightsq.viewer.server import STATIC

THREE = STATIC / "vendor" / "three"
_IMPORT = re.compile(r"""(?:^|\s)(?:import|export)\s[^'"]*?from\s*['"]([^'"]+)['"]|import\s*['"]([^'"]+)['"]""", re.M)


def _import_map() -> dict:
    html = (STATIC / "index.html").read_text()
    return json.loads(re.search(r'<script type="importmap">(.*?)</script>', html, re.S).group(1))["imports"]


def _resolve(spec: str, importer: Path, imports: dict) -> Path:
    if spec.startswith("."):
        return (importer.parent / spec).resolve()
    for prefix, target in sorted(imports.items(), key=lambda kv: -len(kv[0])):
        if spec == prefix or (prefix.endswith("/") and spec.startswith(prefix)):
            url = target + spec[len(prefix):]
            assert url.startswith("/static/"), url
            return (STATIC / url[len("/static/"):]).resolve()
    raise AssertionError(f"{importer.name}: bare import {spec!r} is not in the import map")


def test_every_import_of_the_page_resolves_to_a_vendored_file():
    imports = _import_map()
    todo, seen = [STATIC / "app.js"], set()
    while todo:
        path = todo.pop()
        if path in seen:
            continue
        seen.add(path)
        for m in _IMPORT.finditer(path.read_text("utf-8")):
            target = _resolve(m.group(1) or m.group(2), path, imports)
            assert target.is_file() and STATIC in target.parents, (path, target)
            todo.append(target)
    assert THREE / "build" / "three.core.js" in seen and THREE / "examples/jsm/loaders/GLTFLoader.js" in seen


def test_three_version_and_licence_are_recorded():
    version = (THREE / "VERSION").read_text().strip()
    core = (THREE / "build" / "three.core.js").read_text("utf-8")
    assert f"const REVISION = '{version.split('.')[1]}'" in core
    assert version in (THREE / "README.md").read_text()
    assert "MIT License" in (THREE / "LICENSE").read_text() and "three.js authors" in (THREE / "LICENSE").read_text()


def test_the_page_itself_names_no_network_address():
    for name in ("index.html", "app.js", "style.css"):
        text = (STATIC / name).read_text("utf-8")
        assert not re.search(r"https?://|//cdn|unpkg|jsdelivr", text), name
