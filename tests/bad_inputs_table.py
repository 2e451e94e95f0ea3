"""The generated table of bad inputs that `test_bad_inputs.py` runs through the real `glfd` CLI.

Every input slot of every subcommand (the files it reads: map, demonstration CSV/NPZ, CDMP model, Sawyer
CSV, scenario YAML) x every class of bad file (missing, a directory, unreadable, empty, truncated,
CRC-damaged, another format under the name, non-UTF-8 text, 1e308 and NaN cells, ...), every numeric option
x its out-of-range values, and every output path x every way it can be unwritable or name an input. A few
classes are not bad (a UTF-8 byte-order mark, CRLF line ends, epoch timestamps): they must be accepted.

The files are written once (`make_input_files`) from one small valid set (`good/`); each case names its
arguments with the placeholders {good}, {bad}, {out} (a fresh directory per case) and {unwritable}.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np

REPOSITORY = Path(__file__).resolve().parents[1]
SMALL_SCENE = REPOSITORY / "tests" / "data" / "small_scene.yaml"


@dataclasses.dataclass(frozen=True)
class Case:
    """One row of the table.

    Attributes:
        name: the pytest id, ``command-slot-class``.
        argv: the arguments after ``glfd``, with placeholders.
        code: the expected exit code (2: bad input).
        words: what the output must contain (stderr for a refusal): the file, option or value.
        creates: outputs (with placeholders) an accepted case must write.
        heavy: loads a map and its scene, or runs the command for real (the `slow` part of the table).
        subprocess: run as a `glfd` process (a representative subset), not through `cli.main` in-process.
    """

    name: str
    argv: tuple
    code: int = 2
    words: tuple = ()
    creates: tuple = ()
    heavy: bool = False
    subprocess: bool = False


# ---------------------------------------------------------------------------------------------------------
# The valid inputs and their bad variants


def _good_demo(gha_map):
    """2 s, 41 samples: the tool moves 4 cm between two R* poses of the same orientation (reproducible)."""
    from glfd_drake.demo import Demonstration

    region = np.flatnonzero(gha_map.region)
    first = gha_map.poses[region[0]]
    others = [i for i in region[1:] if np.allclose(gha_map.poses[i, :3, :3], first[:3, :3], atol=1e-9)]
    target = gha_map.poses[min(others, key=lambda i: np.linalg.norm(gha_map.poses[i, :3, 3] - first[:3, 3]))]
    t = np.linspace(0.0, 2.0, 41)
    X = np.repeat(first[None], len(t), axis=0)
    s = (1 - np.cos(np.pi * t / 2.0)) / 2.0
    X[:, :3, 3] = first[:3, 3] + s[:, None] * 0.4 * (target[:3, 3] - first[:3, 3])
    return Demonstration.from_poses(t, X)


def _npz_bytes(**arrays) -> bytes:
    stream = io.BytesIO()
    np.savez(stream, **arrays)
    return stream.getvalue()


def _arrays_of(path) -> dict:
    with np.load(path, allow_pickle=False) as archive:
        return {name: archive[name] for name in archive.files}


def _crc_damaged(data: bytes) -> bytes:
    """The archive with one byte flipped inside the payload of its largest member (its CRC no longer holds)."""
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        info = max(archive.infolist(), key=lambda i: i.file_size)
    local = bytearray(data)
    name_length = int.from_bytes(local[info.header_offset + 26 : info.header_offset + 28], "little")
    extra_length = int.from_bytes(local[info.header_offset + 28 : info.header_offset + 30], "little")
    payload = info.header_offset + 30 + name_length + extra_length
    position = payload + info.compress_size - 9
    local[position] ^= 0xFF
    return bytes(local)


def _huge_header(arrays: dict, name: str) -> bytes:
    """An archive whose member `name` claims 10**12 rows but stores a few bytes (a damaged header)."""
    stream = io.BytesIO()
    with zipfile.ZipFile(stream, "w") as archive:
        for key, value in arrays.items():
            member = io.BytesIO()
            if key == name:
                header = {"descr": "<f8", "fortran_order": False, "shape": (10**12,) + value.shape[1:]}
                np.lib.format.write_array_header_1_0(member, header)
                member.write(b"\x00" * 64)
            else:
                np.lib.format.write_array(member, value)
            archive.writestr(f"{key}.npy", member.getvalue())
    return stream.getvalue()


def _object_array() -> np.ndarray:
    array = np.empty(1, dtype=object)
    array[0] = {"pickled": True}
    return array


def _random_bytes(count=300) -> bytes:
    data = np.random.default_rng(7).bytes(count)
    return b"\x07\x01" + data[2:]  # neither a zip nor an npy magic


class _Archive:
    """A valid `.npz` (its bytes, arrays and JSON metadata), and variants of it with arrays replaced or left out."""

    def __init__(self, path: Path):
        self.bytes = path.read_bytes()
        self.arrays = _arrays_of(path)
        self.metadata = json.loads(str(self.arrays["metadata"])) if "metadata" in self.arrays else None

    def changed(self, **replacements) -> bytes:
        return _npz_bytes(**dict(self.arrays, **replacements))

    def without(self, name: str) -> bytes:
        return _npz_bytes(**{key: value for key, value in self.arrays.items() if key != name})

    def copy_of(self, name: str) -> np.ndarray:
        return self.arrays[name].copy()


def _common_npz_variants(archive: _Archive, demo_text: str, first_name: str) -> dict:
    """Bad variants every `.npz` input shares: {class: bytes}."""
    good, arrays = archive.bytes, archive.arrays
    npy = io.BytesIO()
    np.save(npy, arrays[first_name])
    zip_stream = io.BytesIO()
    with zipfile.ZipFile(zip_stream, "w") as archive:
        archive.writestr("readme.txt", "not arrays")
    return {
        "empty": b"",
        "truncated": good[: len(good) // 2],
        "crc_damaged": _crc_damaged(good),
        "npy_renamed": npy.getvalue(),
        "csv_renamed": demo_text.encode(),
        "random_bytes": _random_bytes(),
        "zip_not_npz": zip_stream.getvalue(),
        "object_array": _npz_bytes(**dict(arrays, **{first_name: _object_array()})),
        "huge_header": _huge_header(arrays, first_name),
    }


def _map_variants(map_path: Path, demo_text: str) -> dict:
    archive = _Archive(map_path)
    poses_nan, poses_huge, edges = archive.copy_of("poses"), archive.copy_of("poses"), archive.copy_of("edges")
    poses_nan[3, 0, 3] = np.nan
    poses_huge[3, 0, 3] = 1e308
    edges[0, 0] = len(poses_nan) + 5
    metadata = archive.metadata
    variants = _common_npz_variants(archive, demo_text, "metadata")
    variants.update(
        metadata_list=archive.changed(metadata=np.array(json.dumps([1, 2]))),
        metadata_not_json=archive.changed(metadata=np.array("{oops")),
        metadata_future=archive.changed(metadata=np.array(json.dumps(dict(metadata, format_version=99)))),
        stale_hash=archive.changed(metadata=np.array(json.dumps(dict(metadata, scenario_hash="0" * 64)))),
        missing_array=archive.without("edges"),
        wrong_shape=archive.changed(configs=archive.arrays["configs"][:, :5]),
        nan_poses=archive.changed(poses=poses_nan),
        huge_poses=archive.changed(poses=poses_huge),
        edge_out_of_range=archive.changed(edges=edges),
        string_array=archive.changed(region=np.array(["yes"] * len(poses_nan))),
    )
    return variants


def _model_variants(model_path: Path, demo_text: str) -> dict:
    archive = _Archive(model_path)
    metadata, weights = archive.metadata, archive.copy_of("weights")
    huge = weights.copy()
    huge[2, 0] = 1e308
    variants = _common_npz_variants(archive, demo_text, "weights")
    variants.update(
        metadata_list=archive.changed(metadata=np.array(json.dumps(["glfd_drake.CartesianDmp"]))),
        metadata_not_json=archive.changed(metadata=np.array("not json")),
        settings_not_dict=archive.changed(metadata=np.array(json.dumps(dict(metadata, settings=[1, 2])))),
        unknown_setting=archive.changed(
            metadata=np.array(json.dumps(dict(metadata, settings=dict(metadata["settings"], bogus=1))))
        ),
        missing_array=archive.without("tau"),
        tau_zero=archive.changed(tau=np.array(0.0)),
        tau_negative=archive.changed(tau=np.array(-2.0)),
        weights_1e308=archive.changed(weights=huge),
        weights_nan=archive.changed(weights=weights * np.nan),
        wrong_shape=archive.changed(weights=weights[:, :5]),
        string_array=archive.changed(tau=np.array("two seconds")),
    )
    return variants


def _demo_npz_variants(demo_npz: Path, demo_text: str) -> dict:
    archive = _Archive(demo_npz)
    t, p, q = (archive.copy_of(name) for name in ("t", "p", "q"))
    t_back = t.copy()
    t_back[5], t_back[6] = t_back[6], t_back[5]
    p_nan, p_huge = p.copy(), p.copy()
    p_nan[4, 1] = np.nan
    p_huge[4, 1] = 1e308
    variants = _common_npz_variants(archive, demo_text, "t")
    variants.update(
        missing_array=archive.without("q"),
        wrong_shape=archive.changed(p=p[:, :2]),
        cell_nan=archive.changed(p=p_nan),
        cell_1e308=archive.changed(p=p_huge),
        too_few=_npz_bytes(t=t[:3], p=p[:3], q=q[:3]),
        non_increasing=archive.changed(t=t_back),
        string_array=archive.changed(t=t.astype(str)),
    )
    return variants


def _replace_cell(text: str, line: int, column: int, value: str) -> str:
    lines = text.splitlines(keepends=True)
    cells = lines[line].rstrip("\n").split(",")
    cells[column] = value
    lines[line] = ",".join(cells) + "\n"
    return "".join(lines)


def _text_variants(text: str, data_line: int = 3) -> dict:
    """Bad (and accepted) variants every text input shares: {class: bytes}."""
    lines = text.splitlines(keepends=True)
    nul = lines.copy()
    nul[data_line] = nul[data_line][:3] + "\x00" + nul[data_line][3:]
    return {
        "empty": b"",
        "latin1": ("# Température de la pièce\n" + text).encode("latin-1"),
        "utf16_bom": text.encode("utf-16"),
        "utf16_no_bom": text.encode("utf-16-le"),
        "binary": _random_bytes() + b"\x00\x00",
        "nul_byte": "".join(nul).encode(),
        "truncated": text.encode()[: len(text) // 2 + 3],
        "bom": b"\xef\xbb\xbf" + text.encode(),  # accepted
        "crlf": text.replace("\n", "\r\n").encode(),  # accepted
    }


def _table_variants(text: str, npz_bytes: bytes, column: int) -> dict:
    """Bad variants every CSV table shares (`column`: a numeric column to spoil): {class: bytes}."""
    lines = text.splitlines(keepends=True)
    header, rows = lines[0], lines[1:]
    back = rows.copy()
    back[4], back[5] = back[5], back[4]
    variants = _text_variants(text)
    variants.update(
        cell_1e308=_replace_cell(text, 3, column, "1e308").encode(),
        cell_nan=_replace_cell(text, 3, column, "nan").encode(),
        cell_word=_replace_cell(text, 3, column, "oops").encode(),
        wrong_header=("time" + header[1:] + "".join(rows)).encode(),
        extra_column=(header.rstrip("\n") + ",w\n" + "".join(r.rstrip("\n") + ",1\n" for r in rows)).encode(),
        header_only=header.encode(),
        non_increasing=(header + "".join(back)).encode(),
        npz_renamed=npz_bytes,
    )
    return variants


def _csv_variants(text: str, npz_bytes: bytes) -> dict:
    """Demonstration CSV: the shared classes plus infinite cells, time and quaternion problems."""
    lines = text.splitlines(keepends=True)
    epoch_rows = []
    for row in lines[1:]:
        cells = row.rstrip("\n").split(",")
        cells[0] = repr(float(cells[0]) + 1.7e9)
        epoch_rows.append(",".join(cells) + "\n")
    variants = _table_variants(text, npz_bytes, column=1)
    variants.update(
        cell_inf=_replace_cell(text, 3, 3, "inf").encode(),
        time_1e12=_replace_cell(text, 40, 0, "1e12").encode(),
        zero_quaternion=_replace_cell(_replace_cell(text, 3, 4, "0"), 3, 5, "0").encode(),
        too_few_rows="".join(lines[:4]).encode(),
        epoch_timestamps=(lines[0] + "".join(epoch_rows)).encode(),  # accepted: absolute timestamps
    )
    return variants


def _sawyer_variants(text: str, npz_bytes: bytes) -> dict:
    """Sawyer joint CSV: the shared classes plus a joint beyond its limit and a recorded base pose that is not
    the scene's, or not a pose."""
    variants = _table_variants(text, npz_bytes, column=2)
    base = "# sawyer_base x,y,z,qw,qx,qy,qz: "
    variants.update(
        joint_beyond_limit=_replace_cell(text, 3, 1, "10.0").encode(),
        base_elsewhere=(base + "5,5,0,1,0,0,0\n" + text).encode(),
        base_garbage=(base + "1,2,oops\n" + text).encode(),
    )
    return variants


def _joints_variants(text: str, npz_bytes: bytes) -> dict:
    """UR joint trajectory CSV: the shared classes plus a joint driven beyond its limits (a well-formed "no")."""
    variants = _table_variants(text, npz_bytes, column=2)
    variants.update(beyond_limits=_replace_cell(text, 3, 1, "10.0").encode())
    return variants


def _urscript_variants(text: str, demo_text: str, npz_bytes: bytes) -> dict:
    """URScript program: the shared text classes plus programs the reader must refuse (a motion command it
    does not understand would reach the robot unchecked)."""
    lines = text.splitlines(keepends=True)
    servoj = next(i for i, line in enumerate(lines) if line.startswith("  servoj("))
    movej = next(i for i, line in enumerate(lines) if line.startswith("  movej("))

    def with_line(index, line):
        return "".join(lines[:index] + [line] + lines[index + 1 :]).encode()

    variants = _text_variants(text, data_line=servoj)
    variants.update(
        csv_text=demo_text.encode(),
        no_end="".join(lines[:-1]).encode(),
        servoj_word=with_line(servoj, lines[servoj].replace("t=0.008", "t=oops")),
        servoj_1e308=with_line(servoj, re.sub(r"\[[^,]*,", "[1e308,", lines[servoj], count=1)),
        servoj_nan=with_line(servoj, "  servoj([nan, 0, 0, 0, 0, 0], t=0.008, lookahead_time=0.1, gain=300.0)\n"),
        two_movej="".join(lines[: movej + 1] + [lines[movej]] + lines[movej + 1 :]).encode(),
        no_servoj="".join(line for line in lines if "servoj(" not in line).encode(),
        npz_renamed=npz_bytes,
        beyond_limits=with_line(servoj, "  servoj([0, 0, 0, 0, 0, 9.0], t=0.008, lookahead_time=0.1, gain=300.0)\n"),
    )
    return variants


def _yaml_variants(text: str, map_bytes: bytes) -> dict:
    lines = text.splitlines(keepends=True)
    tab = lines.copy()
    index = next(i for i, line in enumerate(lines) if line.startswith("  tcp_frame"))
    tab[index] = "\t" + tab[index].lstrip()
    variants = _text_variants(text, data_line=next(i for i, line in enumerate(lines) if "robot_model" in line))
    variants.update(
        npz_renamed=map_bytes,
        top_list=b"- scenario\n- 1\n",
        not_yaml=b"scenario: [unclosed, {\n",
        unknown_key=text.replace("  tcp_frame: tcp\n", "  tcp_frame: tcp\n  bogus_key: 1\n").encode(),
        step_1e308=text.replace("    step: 0.1\n", "    step: 1e308\n").encode(),
        step_tiny=text.replace("    step: 0.1\n", "    step: 1.0e-6\n").encode(),
        step_nan=text.replace("    step: 0.1\n", "    step: .nan\n").encode(),
        seed_negative=text.replace("    seed: 0\n", "    seed: -1\n").encode(),
        python_tag=text.replace("  tcp_frame: tcp\n", "  tcp_frame: !!python/object/apply:os.system [echo]\n").encode(),
        tab_indent="".join(tab).encode(),
        model_missing=text.replace("objects/wall.sdf", "objects/no_such_wall.sdf").encode(),
        home_1e308=text.replace("home_configuration: [0.0,", "home_configuration: [1e308,").encode(),
    )
    return variants


#: The classes of bad (and, in ACCEPTED, good) files of each format, known before the files are written
#: (pytest parametrizes over them); `make_input_files` checks that it writes exactly these.
_NPZ = ["empty", "truncated", "crc_damaged", "npy_renamed", "csv_renamed", "random_bytes", "zip_not_npz"]
_NPZ += ["object_array", "huge_header"]
_TEXT = ["empty", "latin1", "utf16_bom", "utf16_no_bom", "binary", "nul_byte", "truncated", "bom", "crlf"]
SPECIAL_CLASSES = ["missing", "directory", "unreadable", "symlink_loop"]
CLASSES = {
    "map": _NPZ
    + ["metadata_list", "metadata_not_json", "metadata_future", "stale_hash", "missing_array", "wrong_shape"]
    + ["nan_poses", "huge_poses", "edge_out_of_range", "string_array"],
    "model": _NPZ
    + ["metadata_list", "metadata_not_json", "settings_not_dict", "unknown_setting", "missing_array", "tau_zero"]
    + ["tau_negative", "weights_1e308", "weights_nan", "wrong_shape", "string_array"],
    "demo_npz": _NPZ
    + ["missing_array", "wrong_shape", "cell_nan", "cell_1e308", "too_few", "non_increasing"]
    + ["string_array"],
    "demo_csv": _TEXT
    + ["cell_1e308", "cell_nan", "cell_inf", "cell_word", "time_1e12", "zero_quaternion", "wrong_header"]
    + ["extra_column", "header_only", "too_few_rows", "non_increasing", "npz_renamed", "epoch_timestamps"],
    "sawyer_csv": _TEXT
    + ["cell_1e308", "cell_nan", "cell_word", "joint_beyond_limit", "wrong_header", "extra_column", "header_only"]
    + ["non_increasing", "npz_renamed", "base_elsewhere", "base_garbage"],
    "joints_csv": _TEXT
    + ["cell_1e308", "cell_nan", "cell_word", "wrong_header", "extra_column", "header_only", "non_increasing"]
    + ["npz_renamed", "beyond_limits"],
    "urscript": _TEXT
    + ["csv_text", "no_end", "servoj_word", "servoj_1e308", "servoj_nan", "two_movej", "no_servoj", "npz_renamed"]
    + ["beyond_limits"],
    "scene": _TEXT
    + ["npz_renamed", "top_list", "not_yaml", "unknown_key", "step_1e308", "step_tiny", "step_nan"]
    + ["seed_negative", "python_tag", "tab_indent", "model_missing", "home_1e308"],
}
CLASSES = {kind: names + SPECIAL_CLASSES for kind, names in CLASSES.items()}
#: Classes that are not bad: they must be accepted.
ACCEPTED = {"bom", "crlf", "epoch_timestamps"}

FORMATS = {  # format -> (suffix, variants function name)
    "map": ".npz",
    "model": ".npz",
    "demo_npz": ".npz",
    "demo_csv": ".csv",
    "sawyer_csv": ".csv",
    "joints_csv": ".csv",
    "urscript": ".script",
    "scene": ".yaml",
}


def _unreadable_target() -> Path | None:
    """A path the current user cannot read even as root (/proc/1/environ in a container), or None."""
    candidate = Path("/proc/1/environ")
    try:
        candidate.read_bytes()
    except PermissionError:
        return candidate
    except OSError:
        return None
    return None


def unwritable_directory(root: Path) -> Path:
    """A directory no file can be created in: /sys when that holds (even for root), else a 0555 directory."""
    try:
        probe = Path("/sys") / ".glfd-probe"
        probe.write_text("")
        probe.unlink()
    except OSError:
        link = root / "unwritable"
        if not link.exists():
            link.symlink_to("/sys")
        return link
    directory = root / "unwritable"
    directory.mkdir(exist_ok=True)
    directory.chmod(0o555)
    return directory


def make_input_files(root: Path) -> dict:
    """Writes good/ (map, demonstration CSV/NPZ, model, Sawyer CSV, scene) and bad/ (every variant)."""
    from glfd_drake.cdmp import CartesianDmp
    from glfd_drake.gha.region import GhaMap
    from glfd_drake.reproduction.joint_trajectory import JointTrajectory
    from glfd_drake.robot_programs import ServoSettings, write_urscript
    from glfd_drake.systems.pose_sources import write_sawyer_trajectory_csv

    good, bad = root / "good", root / "bad"
    good.mkdir(parents=True)
    bad.mkdir()
    scene = good / "scene.yaml"
    shutil.copy(SMALL_SCENE, scene)
    gha_map = GhaMap.build(scene, progress=False)
    gha_map.save(good / "map.npz")
    demo = _good_demo(gha_map)
    demo.to_csv(good / "demo.csv")
    demo.to_npz(good / "demo.npz")
    CartesianDmp(10).fit(demo).save(good / "model.npz")
    t = np.linspace(0.0, 1.0, 21)
    q = np.zeros((len(t), 7))
    q[:, 1] = -0.5 + 0.3 * t
    q[:, 3] = 1.0
    write_sawyer_trajectory_csv(good / "sawyer.csv", t, q)
    t = np.arange(0.0, 2.0, 0.008)  # a slow UR5 motion within every limit, at the servo period
    q = np.tile(gha_map.configs[np.flatnonzero(gha_map.region)[0]], (len(t), 1))
    q[:, 0] += 0.02 * (1 - np.cos(np.pi * t / 2.0)) / 2.0
    joints = JointTrajectory(t, q)
    joints.to_csv(good / "joints.csv")
    write_urscript(joints, good / "program.script", ServoSettings(period=0.008))
    (good / "scene_as.npz").write_bytes(scene.read_bytes())  # a YAML under a map's name (map -o == input)
    long_t = np.linspace(0.0, 30.0, 601)  # a 30 s demonstration for the signal cases
    long_X = np.repeat(demo.poses()[:1], len(long_t), axis=0)
    long_X[:, 0, 3] += 0.01 * np.sin(long_t)
    type(demo).from_poses(long_t, long_X).to_csv(good / "long_demo.csv")

    demo_text = (good / "demo.csv").read_text()
    variants = {
        "map": _map_variants(good / "map.npz", demo_text),
        "model": _model_variants(good / "model.npz", demo_text),
        "demo_npz": _demo_npz_variants(good / "demo.npz", demo_text),
        "demo_csv": _csv_variants(demo_text, (good / "demo.npz").read_bytes()),
        "sawyer_csv": _sawyer_variants((good / "sawyer.csv").read_text(), (good / "demo.npz").read_bytes()),
        "joints_csv": _joints_variants((good / "joints.csv").read_text(), (good / "demo.npz").read_bytes()),
        "urscript": _urscript_variants(
            (good / "program.script").read_text(), demo_text, (good / "demo.npz").read_bytes()
        ),
        "scene": _yaml_variants(scene.read_text(), (good / "map.npz").read_bytes()),
    }
    unreadable = _unreadable_target()
    for kind, suffix in FORMATS.items():
        for name, data in variants[kind].items():
            (bad / f"{kind}-{name}{suffix}").write_bytes(data)
        (bad / f"{kind}-directory{suffix}").mkdir()
        loop = bad / f"{kind}-symlink_loop{suffix}"
        loop.symlink_to(loop.name)
        target = bad / f"{kind}-unreadable{suffix}"
        if unreadable is not None:
            target.symlink_to(unreadable)
        else:  # an ordinary user: a file without read permission
            target.write_bytes(b"secret")
            target.chmod(0)
    for kind in FORMATS:
        assert sorted(list(variants[kind]) + SPECIAL_CLASSES) == sorted(CLASSES[kind]), kind
    return dict(good=good, bad=bad, unwritable=unwritable_directory(root))


# ---------------------------------------------------------------------------------------------------------
# Which subcommand reads which slot, and how

MAP, DEMO, MODEL, SCENE = "{good}/map.npz", "{good}/demo.csv", "{good}/model.npz", "{good}/scene.yaml"
JOINTS = "{good}/joints.csv"
SUGGEST = ("--object", "box:0.1,0.1,0.1", "--seam=-0.04,0,0.1:0.04,0,0.1")
STUDY = ("--participants", "1", "--attempts", "1")

#: slot -> [(command, argv template with {file}, outputs an accepted run writes)]
SLOTS = {
    "map": [
        ("inspect", ("inspect", "{file}"), ()),
        (
            "guide",
            ("guide", "{file}", "--source", f"replay:{DEMO}", "--realtime", "0", "--record", "{out}/rec.csv"),
            (),
        ),
        ("reproduce", ("reproduce", "{file}", DEMO, "-o", "{out}/joints.csv", "--report", "{out}/report.json"), ()),
        ("study", ("study", "--map", "{file}", "--out", "{out}/study", *STUDY), ()),
        ("suggest", ("suggest", "{file}", *SUGGEST, "--html", "{out}/suggest.html"), ()),
        ("validate", ("validate", "--map", "{file}", "--out", "{out}/validation", "--no-html", "--quiet"), ()),
    ],
    "demo": [
        ("learn", ("learn", "{file}", "-o", "{out}/model.npz"), ("{out}/model.npz",)),
        ("reproduce", ("reproduce", MAP, "{file}", "-o", "{out}/joints.csv"), ("{out}/joints.csv",)),
        (
            "guide",
            ("guide", MAP, "--source", "replay:{file}", "--realtime", "0", "--record", "{out}/rec.csv"),
            ("{out}/rec.csv",),
        ),
    ],
    "model": [
        ("rollout", ("rollout", "{file}", "-o", "{out}/rollout.csv"), ()),
        ("reproduce", ("reproduce", MAP, DEMO, "--model", "{file}", "-o", "{out}/joints.csv"), ()),
    ],
    "sawyer_csv": [
        (
            "guide",
            ("guide", MAP, "--source", "sawyer:{file}", "--realtime", "0", "--record", "{out}/rec.csv"),
            ("{out}/rec.csv",),
        ),
    ],
    "joints": [
        ("export", ("export", "{file}", "--urscript", "{out}/p.script", "--ros2", "{out}/p.yaml"), ("{out}/p.script",)),
    ],
    "urscript": [("execute", ("execute", "{file}", "--robot", "127.0.0.1"), ())],
    "scene": [
        ("map", ("map", "{file}", "-o", "{out}/map.npz", "--quiet"), ("{out}/map.npz",)),
        (
            "guide",
            ("guide", MAP, "--scenario", "{file}", "--source", f"replay:{DEMO}", "--realtime", "0"),
            (),
        ),
        (
            "reproduce",
            ("reproduce", MAP, DEMO, "--scenario", "{file}", "-o", "{out}/joints.csv"),
            ("{out}/joints.csv",),
        ),
        ("study", ("study", "--map", MAP, "--scenario", "{file}", "--out", "{out}/study", *STUDY), ()),
        ("suggest", ("suggest", MAP, "--scenario", "{file}", *SUGGEST), ()),
        (
            "validate",
            ("validate", "--scenario", "{file}", "--map", MAP, "--out", "{out}/validation", "--no-html", "--quiet"),
            (),
        ),
        (
            "demo",
            (
                "demo",
                "--scenario",
                "{file}",
                "--out",
                "{out}/demo",
                "--cache-dir",
                "{out}/cache",
                "--participants",
                "0",
                "--no-html",
                "--quiet",
            ),
            (),
        ),
    ],
}
SLOT_FORMATS = {"map": ["map"], "demo": ["demo_csv", "demo_npz"], "model": ["model"], "sawyer_csv": ["sawyer_csv"]}
SLOT_FORMATS.update(scene=["scene"], joints=["joints_csv"], urscript=["urscript"])
#: Commands whose accepted runs are cheap enough for the table (the others share the same readers).
ACCEPTED_RUNS = {"learn", "reproduce", "guide", "map", "export", "execute"}
#: Classes whose failure is found only after the map and its scene are loaded.
LATE_CLASSES = {"stale_hash", "base_elsewhere"}
#: (command, class) whose answer is not exit 2: `glfd inspect` shows a stale map's contents with a warning.
NOT_REFUSED = {
    ("inspect", "stale_hash"): (0, ("the map is stale",)),
    ("export", "beyond_limits"): (3, ("not exported: the trajectory breaks the ur5 limits",)),
    ("execute", "beyond_limits"): (3, ("not sent: the program breaks the ur5 limits",)),
}


def _file_cases() -> list[Case]:
    cases = []
    for slot, commands in SLOTS.items():
        for kind in SLOT_FORMATS[slot]:
            suffix = FORMATS[kind]
            for index, (command, template, creates) in enumerate(commands):
                for class_number, name in enumerate(CLASSES[kind]):
                    accepted = name in ACCEPTED
                    if accepted and command not in ACCEPTED_RUNS:
                        continue
                    path = f"{{bad}}/{kind}-{name}{suffix}"
                    argv = tuple(part.replace("{file}", path) for part in template)
                    # The scene slot of map-loading commands, accepted runs and late classes load the map
                    # and its scene or run for real; the rest fail on the file itself.
                    heavy = accepted or name in LATE_CLASSES or (slot == "scene" and command != "map")
                    code, words = (0, ()) if accepted else (2, (f"{kind}-{name}{suffix}",))
                    code, words = NOT_REFUSED.get((command, name), (code, words))
                    cases.append(
                        Case(
                            name=f"{command}-{kind}-{name}",
                            argv=argv,
                            code=code,
                            words=words,
                            creates=creates if accepted else (),
                            heavy=heavy,
                            subprocess=class_number % 20 == (7 * index) % 20,
                        )
                    )
    return cases


# ---------------------------------------------------------------------------------------------------------
# Numeric options and option strings

#: command -> (valid argv, [(option, [bad values])]); each bad value must exit 2 naming the option
OPTIONS = {
    "map": (
        ("map", SCENE, "-o", "{out}/map.npz", "--quiet"),
        [
            ("--seed", ["-1", "abc"]),
            ("--workers", ["0", "-1", "1000", "two"]),
            ("--chunk-poses", ["0", "-5"]),
            ("--chunk-edges", ["0", "-5"]),
            ("--scheduler-timeout", ["0", "-1", "nan", "inf"]),
            ("--scheduler", ["not-an-address", "http://127.0.0.1:8787", "tcp://a b:1", "tcp://:"]),
        ],
    ),
    "guide": (
        ("guide", MAP, "--source", f"replay:{DEMO}", "--record", "{out}/rec.csv"),
        [
            ("--realtime", ["-1", "nan", "inf", "-inf", "fast"]),
            ("--duration", ["0", "-1", "nan", "inf"]),
            ("--object", ["box:1e308,1,1@0.5,0,0", "box:0.1,0.1,0.1@1e308,0,0", "box:-1,1,1@0,0,0", "cone:1@0,0,0"]),
            ("--source", ["replay:", "nope:x", "udp:abc", "udp:70000", "replay:{good}/absent.csv"]),
        ],
    ),
    "learn": (
        ("learn", DEMO, "-o", "{out}/model.npz"),
        [
            ("--kernels", ["1", "0", "-3", "100000", "many"]),
            ("--resample", ["0", "-1", "nan", "inf", "1e9", "1e308"]),
            ("--smooth", ["0", "-1", "nan", "inf", "1e308"]),
            ("--phase", ["linear"]),
        ],
    ),
    "rollout": (
        ("rollout", MODEL, "-o", "{out}/rollout.csv"),
        [
            ("--duration", ["0", "-1", "nan", "inf", "1e9"]),
            ("--dt", ["0", "-1", "nan", "inf", "1e-9"]),
            ("--settle", ["-1", "nan", "inf", "1e9"]),
            ("--goal", ["1,2,3", "nan,0,0,1,0,0,0", "1e308,0,0,1,0,0,0", "0.5,0,0.3,0,0,0,0", "a,b,c,d,e,f,g"]),
            ("--start", ["0.5,0,0.3,2,0,0,0", "1,2,3,4,5,6,7,8"]),
        ],
    ),
    "reproduce": (
        ("reproduce", MAP, DEMO, "--fit", "-o", "{out}/joints.csv"),
        [
            ("--kernels", ["1", "100000"]),
            ("--dt", ["0", "-1", "nan", "1e-9"]),
            ("--duration", ["0", "nan", "inf", "1e9"]),
            ("-k", ["0", "-1", "100000"]),
            ("--method", ["best"]),
            ("--tool-speed", ["0", "-1", "nan"]),
        ],
    ),
    "export": (
        ("export", JOINTS, "--urscript", "{out}/p.script"),
        [
            ("--period", ["0", "-1", "nan", "inf"]),
            ("--lookahead", ["0", "-1", "nan", "5"]),
            ("--gain", ["0", "-1", "nan", "1e9"]),
            ("--model", ["ur99"]),
            ("--urscript", ["{good}/joints.csv"]),
        ],
    ),
    "execute": (
        ("execute", "{good}/program.script", "--robot", "127.0.0.1"),
        [("--port", ["0", "-1", "70000", "x"]), ("--model", ["ur99"])],
    ),
    "study": (
        ("study", "--map", MAP, "--out", "{out}/study"),
        [
            ("--participants", ["0", "-1", "100000"]),
            ("--seed", ["-1"]),
            ("--attempts", ["0", "1000"]),
        ],
    ),
    "suggest": (
        ("suggest", MAP, *SUGGEST),
        [
            ("--count", ["0", "-1", "100000"]),
            ("--yaw-step", ["0", "-1", "nan", "361", "1e-6"]),
            ("--step", ["0", "-0.1", "nan", "1e-6"]),
            ("--margin", ["-1", "nan"]),
            ("--standoff", ["-1", "nan", "inf"]),
        ],
    ),
    "demo": (
        ("demo", "--out", "{out}/demo", "--cache-dir", "{out}/cache", "--no-html", "--quiet"),
        [("--participants", ["-1", "100000"]), ("--seed", ["-1"])],
    ),
}
#: Options whose value replaces an option of the valid argv rather than being appended.
REPLACES = {("suggest", "--object"), ("suggest", "--seam"), ("guide", "--source")}
#: Bad values found only once the map is loaded (a size that depends on the map).
LATE_VALUES = {("suggest", "--step", "1e-6"), ("suggest", "--yaw-step", "1e-6")}
SUGGEST_SPECS = [
    ("--object", ["box:1e308,1,1", "box:0,1,1", "sphere:0.1", "box:a,b,c", "cylinder:1,2"]),
    ("--seam", ["1,2:3", "nan,0,0:1,0,0", "1e308,0,0:-1e308,0,0", "0,0,0:0,0,0", "1,2,3"]),
]


def _with_option(argv: tuple, option: str, value: str) -> tuple:
    """argv with `option value` (replacing the option's earlier value, or a --seam= form, if any)."""
    if option in argv:
        index = argv.index(option)
        return argv[:index] + (option, value) + argv[index + 2 :]
    for index, part in enumerate(argv):
        if part.startswith(option + "="):
            return argv[:index] + (f"{option}={value}",) + argv[index + 1 :]
    return argv + ((f"{option}={value}",) if value.startswith("-") else (option, value))


def _option_cases() -> list[Case]:
    cases = []
    for command, (valid, options) in OPTIONS.items():
        if command == "suggest":
            options = options + SUGGEST_SPECS
        for option_number, (option, values) in enumerate(options):
            for value_number, value in enumerate(values):
                cases.append(
                    Case(
                        name=f"{command}-option{option}={value}",
                        argv=_with_option(valid, option, value),
                        words=(option.lstrip("-") if option != "-k" else "-k",),
                        heavy=(command, option, value) in LATE_VALUES,
                        subprocess=value_number == 0 and option_number % 3 == 0,
                    )
                )
    return cases


# ---------------------------------------------------------------------------------------------------------
# Output paths

#: (command, output option, valid argv without the option, [input paths the output must never replace])
OUTPUTS = [
    ("map", "-o", ("map", "{good}/scene_as.npz", "--quiet"), ["{good}/scene_as.npz"]),
    ("learn", "-o", ("learn", DEMO), [DEMO]),
    ("learn", "-o", ("learn", "{good}/demo.npz"), ["{good}/demo.npz"]),
    ("rollout", "-o", ("rollout", MODEL), [MODEL]),
    ("reproduce", "-o", ("reproduce", MAP, DEMO, "--model", MODEL, "--scenario", SCENE), [MAP, DEMO, MODEL, SCENE]),
    ("reproduce", "--report", ("reproduce", MAP, DEMO, "--model", MODEL), [MAP, DEMO, MODEL]),
    ("guide", "--record", ("guide", MAP, "--source", f"replay:{DEMO}", "--scenario", SCENE), [MAP, DEMO, SCENE]),
    ("guide", "--html", ("guide", MAP, "--source", "sawyer:{good}/sawyer.csv"), [MAP, "{good}/sawyer.csv"]),
    ("suggest", "--html", ("suggest", MAP, *SUGGEST, "--scenario", SCENE), [MAP, SCENE]),
    ("reproduce", "--retimed", ("reproduce", MAP, DEMO), [MAP, DEMO]),
    ("reproduce", "--urscript", ("reproduce", MAP, DEMO, "--model", MODEL), [MAP, DEMO, MODEL]),
    ("reproduce", "--ros2", ("reproduce", MAP, DEMO), [MAP, DEMO]),
    ("export", "--urscript", ("export", JOINTS), [JOINTS]),
    ("export", "--ros2", ("export", JOINTS), [JOINTS]),
]
#: (command, directory option, valid argv without it, inputs)
OUTPUT_DIRECTORIES = [
    ("study", "--out", ("study", "--map", MAP), [MAP]),
    ("validate", "--out", ("validate", "--map", MAP), [MAP]),
    ("demo", "--out", ("demo", "--scenario", SCENE), [SCENE]),
    ("demo", "--cache-dir", ("demo", "--scenario", SCENE, "--out", "{out}/d"), [SCENE]),
    ("validate", "--cache-dir", ("validate", "--map", MAP, "--out", "{out}/v"), [MAP]),
    ("map", "--resume", ("map", SCENE, "-o", "{out}/m.npz"), [SCENE]),
    ("map", "--scratch", ("map", SCENE, "-o", "{out}/m.npz", "--workers", "1"), [SCENE]),
]
OUTPUT_CLASSES = {
    "is_a_directory": "{out}/a_directory",
    "under_a_file": "{out}/a_file/x.out",
    "unwritable": "{unwritable}/x.out",
}


OUTPUT_DIRECTORY_CLASSES = {
    "is_a_file": "{out}/a_file",
    "under_a_file": "{out}/a_file/sub",
    "unwritable": "{unwritable}/d",
}


def _output_path_cases(kind: str, table, classes: dict, subprocess_rule) -> list[Case]:
    """Each output option of `table` x each unwritable class and each input it could replace."""
    cases = []
    for number, (command, option, valid, inputs) in enumerate(table):
        paths = dict(classes, **{f"is_input_{i}": path for i, path in enumerate(inputs)})
        for class_number, (name, path) in enumerate(paths.items()):
            cases.append(
                Case(
                    name=f"{command}-{kind}{option}-{name}-{number}",
                    argv=_with_option(valid, option, path),
                    words=(option, Path(path).name),
                    subprocess=subprocess_rule(number, class_number),
                )
            )
    return cases


def _output_cases() -> list[Case]:
    two_outputs = ("reproduce", MAP, DEMO, "-o", "{out}/same.csv", "--report", "{out}/same.csv")
    return (
        _output_path_cases("output", OUTPUTS, OUTPUT_CLASSES, lambda n, c: c == n % 3 and n % 2 == 0)
        + [Case("reproduce-outputs-named-twice", two_outputs, words=("--output", "--report", "same.csv"))]
        + _output_path_cases(
            "directory", OUTPUT_DIRECTORIES, OUTPUT_DIRECTORY_CLASSES, lambda n, c: c == n % 4 and n % 2 == 1
        )
    )


def all_cases() -> list[Case]:
    """The whole table (file classes, options, outputs); signals and faults are in test_bad_inputs.py."""
    return _file_cases() + _option_cases() + _output_cases()


def resolve(argument: str, files: dict, out: Path) -> str:
    """An argument with its placeholders filled in."""
    return (
        argument.replace("{good}", str(files["good"]))
        .replace("{bad}", str(files["bad"]))
        .replace("{unwritable}", str(files["unwritable"]))
        .replace("{out}", str(out))
    )


def prepare_output_directory(out: Path) -> None:
    """The case's output directory, with a directory and a plain file for the output-path classes."""
    out.mkdir(parents=True)
    (out / "a_directory").mkdir()
    (out / "a_file").write_text("a plain file\n")


def snapshot(*directories: Path) -> dict:
    """{path: state} of everything under the directories, symlinks not followed. A file's state is its
    inode, size, modification time and mode: an atomic replace changes the inode, a write in place the
    time (cheaper than hashing every input twice per case, and as strict for what a command can do)."""
    state = {}
    for directory in directories:
        for path in sorted(Path(directory).rglob("*")) if Path(directory).is_dir() else []:
            if path.is_symlink():
                state[str(path)] = ("link", os.readlink(path))
            elif path.is_dir():
                state[str(path)] = ("dir", None)
            else:
                status = path.stat()
                state[str(path)] = ("file", status.st_ino, status.st_size, status.st_mtime_ns, status.st_mode)
    return state
