"""sb3_gr2po.common.files: whole-or-nothing writes with a plain open's permissions, the umask left alone."""

import os
import stat

import pytest

from sb3_gr2po.common.files import new_temporary_file, write_atomic


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_write_atomic_has_a_plain_open_s_permissions_and_leaves_nothing_behind(tmp_path, umask):
    previous = os.umask(umask)
    try:
        write_atomic(tmp_path / "sub" / "a.csv", b"one\n")
        (tmp_path / "sub" / "plain").write_bytes(b"")
        assert os.umask(umask) == umask
    finally:
        os.umask(previous)
    target = tmp_path / "sub" / "a.csv"
    assert target.read_bytes() == b"one\n"
    assert stat.S_IMODE(target.stat().st_mode) == stat.S_IMODE((tmp_path / "sub" / "plain").stat().st_mode) == 0o666 & ~umask
    assert sorted(p.name for p in target.parent.iterdir()) == ["a.csv", "plain"]


def test_a_failed_write_keeps_the_old_file_and_removes_its_temporary(tmp_path):
    target = tmp_path / "a.csv"
    write_atomic(target, b"old\n")

    with pytest.raises(TypeError):
        write_atomic(target, "not bytes")  # type: ignore[arg-type]  # the write fails after the temporary exists
    assert target.read_bytes() == b"old\n" and [p.name for p in tmp_path.iterdir()] == ["a.csv"]


def test_temporary_files_never_collide(tmp_path):
    names = {new_temporary_file(tmp_path, "x.zip") for _ in range(50)}
    assert len(names) == 50 and all(p.exists() and p.name.startswith(".x.zip.") for p in names)
