"""Every name CONTRIBUTING.md's "Public API" section lists is importable where it says."""

from __future__ import annotations

import importlib
import re

import pytest

from bench.paths import REPO_ROOT

SECTION = (REPO_ROOT / "CONTRIBUTING.md").read_text().split("## Public API", 1)[1].split("\n## ")[0]
ENTRIES = re.findall(r"^- `([\w.]+)`: (.+?)(?=^- |^\n|\Z)", SECTION, re.M | re.S)
NAMES = [(module, name) for module, names in ENTRIES for name in re.findall(r"`(\w+)`", names)]


def test_the_section_lists_modules_and_names():
    assert len(ENTRIES) >= 15 and len(NAMES) >= 50


@pytest.mark.parametrize(("module", "name"), NAMES)
def test_a_public_name_is_importable_where_the_docs_say(module, name):
    assert hasattr(importlib.import_module(module), name)
