"""The cache's address function and lock (bench.paths)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from bench.paths import content_key


def test_content_key_is_the_sha256_of_the_sorted_json_then_the_chunks():
    payload = {"b": [1, 2.5], "a": {"z": None, "y": "text"}}
    expected = hashlib.sha256(b'{"a": {"y": "text", "z": null}, "b": [1, 2.5]}' + b"\x00\x01")
    assert content_key(payload, b"\x00", b"\x01") == expected.hexdigest()[:16]
    assert (
        content_key(payload, digits=12)
        == hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:12]
    )


def test_content_key_changes_with_any_input_and_writes_what_json_lacks_as_text():
    keys = {
        content_key({"a": 1}),
        content_key({"a": 2}),
        content_key({"a": 1}, b"x"),
        content_key({"a": 1}, b"y"),
    }
    assert len(keys) == 4
    assert content_key({"a": 1}) == content_key({"a": 1})
    assert content_key({"path": Path("/x")}) == content_key({"path": "/x"})
