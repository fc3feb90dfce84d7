"""Files are written whole or not at all, with the usual permissions."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from hea_opt.fileio import atomic_write, write_csv_columns, write_text


def test_written_file_has_umask_permissions(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        write_text(tmp_path / "a.txt", "hello")
    finally:
        os.umask(old)
    mode = stat.S_IMODE((tmp_path / "a.txt").stat().st_mode)
    assert mode == 0o644
    assert (tmp_path / "a.txt").read_text() == "hello"


def test_failed_write_leaves_nothing_behind(tmp_path: Path) -> None:
    def boom(tmp: Path) -> None:
        tmp.write_text("half a file")
        raise RuntimeError("killed mid-write")

    with pytest.raises(RuntimeError):
        atomic_write(tmp_path / "b.csv", boom)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_old_file_whole(tmp_path: Path) -> None:
    target = tmp_path / "c.csv"
    write_csv_columns(target, ["x", "y"], [[1.0, 2.0], [3.0, 4.0]])
    before = target.read_text()
    with pytest.raises(ValueError):  # unequal columns: zip(strict=True) refuses mid-write
        write_csv_columns(target, ["x", "y"], [[1.0, 2.0, 5.0], [3.0, 4.0]])
    assert target.read_text() == before == "x,y\n1,3\n2,4\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.csv"]


def test_csv_errors_name_the_file_line_even_after_blank_lines(tmp_path: Path) -> None:
    from hea_opt.errors import InvalidInputError
    from hea_opt.trajectory import Trajectory

    f = tmp_path / "ref.csv"
    # line 1 header, 2 data, 3 blank, 4 data, 5 blank, 6 data going back in time
    f.write_text("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.2\n\n1,10,0.2\n\n0.5,0,0.2\n")
    with pytest.raises(InvalidInputError, match=r"line 6: t_s must be strictly increasing"):
        Trajectory.from_csv(f)
    f.write_text("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.2\n\n1,x,0.2\n")
    with pytest.raises(InvalidInputError, match=r"line 4: angle_deg is not a number: 'x'"):
        Trajectory.from_csv(f)
    f.write_bytes(b"t_s,angle_deg,stiffness_nm_per_rad\n\xff\xfe\n")
    with pytest.raises(InvalidInputError, match="not a text file"):
        Trajectory.from_csv(f)
