"""Provenance: the commit ignores the published outputs' changes."""

from __future__ import annotations

import subprocess

from bench import provenance


def test_code_commit_ignores_the_published_outputs(tmp_path, monkeypatch):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    for folder in ("bench", "results", "paper_tables"):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "file.txt").write_text("a")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "init")
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True, text=True, check=True
    ).stdout.strip()
    monkeypatch.setattr(provenance, "REPO_ROOT", tmp_path)

    def commit() -> str:
        provenance.code_commit.cache_clear()
        return provenance.code_commit()

    (tmp_path / "results" / "file.txt").write_text("b")
    (tmp_path / "paper_tables" / "file.txt").write_text("b")
    assert commit() == head
    (tmp_path / "bench" / "file.txt").write_text("b")
    assert commit() == f"{head}+dirty"
    provenance.code_commit.cache_clear()
