"""rins_tools is importable from the workspace, served from this source tree (the
--symlink-install build links the module, so edits need no rebuild), and its manifest
and setup.py agree on name and version."""
from __future__ import annotations

import pathlib
import re
import xml.etree.ElementTree as ET

import rins_tools

PKG_DIR = pathlib.Path(__file__).resolve().parents[1]


def test_imported_from_this_source_tree():
    assert pathlib.Path(rins_tools.__file__).resolve().parent == PKG_DIR / "rins_tools"


def test_manifest_and_setup_agree():
    manifest = ET.parse(PKG_DIR / "package.xml").getroot()
    setup = (PKG_DIR / "setup.py").read_text()
    assert manifest.findtext("name") == "rins_tools"
    assert re.search(r"version='([^']+)'", setup).group(1) == manifest.findtext("version")
