"""Output paths are checked before the work and written atomically."""

import os

import pytest

from capsule.outputs import OutputPathError, atomic_output, check_output_path


def test_creates_missing_parent_folders(tmp_path):
    target = check_output_path(tmp_path / "a" / "b" / "out.nc")
    assert target.parent.is_dir()
    assert not target.exists()


def test_directory_is_refused_with_the_option_named(tmp_path):
    with pytest.raises(OutputPathError, match=r"--plot .* is a directory"):
        check_output_path(tmp_path, option="--plot")


def test_parent_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputPathError, match="parent of the path is a file"):
        check_output_path(tmp_path / "file" / "out.nc")


def test_atomic_output_keeps_the_old_file_when_the_write_fails(tmp_path):
    target = tmp_path / "result.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_output(target) as temporary:
        temporary.write_text("half")
        raise RuntimeError("interrupted")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.txt"]


def test_atomic_output_replaces_on_success_with_umask_mode(tmp_path):
    target = tmp_path / "result.txt"
    with atomic_output(target) as temporary:
        temporary.write_text("new")
    assert target.read_text() == "new"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_a_wrong_format_is_refused_before_any_folder_is_made(tmp_path):
    from capsule.outputs import FIGURE_SUFFIXES

    with pytest.raises(OutputPathError, match=r"--plot .*format must be \.pdf, \.svg, \.png"):
        check_output_path(tmp_path / "new" / "figure.jpg", "--plot", suffixes=FIGURE_SUFFIXES)
    assert not (tmp_path / "new").exists()
