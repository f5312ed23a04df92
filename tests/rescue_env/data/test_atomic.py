"""Atomic outputs: the target appears whole or not at all, also when the writer is killed."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

from rescue_env.data.atomic import atomic_path, partial_path, write_json_atomic, write_text_atomic


def test_the_partial_name_keeps_the_extension_and_hides_the_file(tmp_path):
    tmp = partial_path(tmp_path / "rescue.mp4")
    assert tmp.parent == tmp_path and tmp.suffix == ".mp4" and tmp.name.startswith(".rescue.")
    assert partial_path(tmp_path / "rescue.mp4") != tmp


def test_success_replaces_the_target_and_leaves_nothing_else(tmp_path):
    target = tmp_path / "sub" / "summary.json"
    write_json_atomic(target, {"a": 1})
    write_text_atomic(target, "second\n")
    assert target.read_text() == "second\n"
    assert [p.name for p in target.parent.iterdir()] == ["summary.json"]


def test_an_error_keeps_the_old_file_and_removes_the_partial(tmp_path):
    target = tmp_path / "log.npz"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer failed")
    assert target.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["log.npz"]


def test_a_killed_writer_leaves_the_old_file_untouched(tmp_path):
    target = tmp_path / "model.zip"
    target.write_text("complete old model")
    child = textwrap.dedent(
        f"""
        import sys, time
        from rescue_env.data.atomic import atomic_path
        with atomic_path({str(target)!r}) as tmp:
            tmp.write_bytes(b"x" * 1_000_000)
            print("writing", flush=True)
            time.sleep(60)
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "writing"
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        proc.kill()
    assert target.read_text() == "complete old model"
    partials = [p for p in tmp_path.iterdir() if p.name != "model.zip"]
    assert len(partials) == 1 and partials[0].name.startswith(".model.")  # hidden, never the target
