"""Atomic writes: a failure part-way leaves the previous file intact and no temporary behind."""

import numpy as np
import pytest

from glfd_drake.atomic_files import atomic_output, save_figure_atomically, savez_atomically, write_text_atomically


def test_failed_write_keeps_the_previous_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "report.json"
    write_text_atomically(target, "old\n")
    with pytest.raises(RuntimeError):
        with atomic_output(target) as temporary:
            temporary.write_text("half of the new cont")
            raise RuntimeError("crash while writing")
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]


def test_npz_is_written_at_exactly_the_given_name_and_loads_without_pickle(tmp_path):
    target = tmp_path / "nested" / "map.bin"
    savez_atomically(target, a=np.arange(3.0), s=np.array("text"))
    with np.load(target, allow_pickle=False) as archive:
        np.testing.assert_array_equal(archive["a"], [0.0, 1.0, 2.0])
        assert str(archive["s"]) == "text"
    assert [p.name for p in target.parent.iterdir()] == ["map.bin"]


def test_figure_format_follows_the_destination_suffix(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(1, 1))
    path = save_figure_atomically(figure, tmp_path / "plot.png", dpi=20)
    plt.close(figure)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_new_files_follow_the_umask_and_replaced_files_keep_their_mode(tmp_path):
    import os
    import stat

    previous = os.umask(0o027)
    try:
        fresh = write_text_atomically(tmp_path / "fresh.csv", "a\n")
        assert stat.S_IMODE(fresh.stat().st_mode) == 0o640  # 0666 minus the umask, as open() would give
        os.umask(0o002)
        assert stat.S_IMODE(write_text_atomically(tmp_path / "group.csv", "a\n").stat().st_mode) == 0o664
        shared = tmp_path / "shared.csv"
        shared.write_text("old\n")
        shared.chmod(0o604)
        write_text_atomically(shared, "new\n")
        assert stat.S_IMODE(shared.stat().st_mode) == 0o604 and shared.read_text() == "new\n"
        savez_atomically(shared.with_suffix(".npz"), a=np.zeros(2))
        assert stat.S_IMODE(shared.with_suffix(".npz").stat().st_mode) == 0o664
    finally:
        os.umask(previous)
