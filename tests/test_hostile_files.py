"""Hostile files: every loader of the library API refuses them with its one input-error type, quickly.

Property-based (Hypothesis): random bytes, wrong encodings, deep nesting,
alias bombs, extreme and non-finite numbers, duplicate keys and truncations
of valid files. The promise checked for every input: the loader returns a
valid object or raises the one input error (basekit.errors.InputError)
with one line naming the file; nothing else escapes, and nothing is written.
"""

from __future__ import annotations

import json
import math
import os
import time
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from basekit.errors import InputError
from basekit.userfiles import MAX_DEPTH, json_depth, parse_json, parse_yaml, read_text
from neuromod.grn import MAX_PROTEINS, Genome
from neuromod.io import load_q_table, save_npz
from neuromod.maps import load_map
from robotsim.room import load_room
from robotsim.sensorlog import load_log
from robotsim.config import SimConfig
from tests.support import MAPS, genome_path

GENOME = genome_path("best_obstacles30")
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _file(tmp_path, name: str, data: bytes):
    path = tmp_path / name
    path.write_bytes(data)
    return path


def _text_loaders():
    """(name, loader, its input-error type, file suffix) for every loader of a text file."""
    return [
        ("grid map", load_map, InputError, ".yaml"),
        ("room", load_room, InputError, ".yaml"),
        ("sim config", SimConfig.from_yaml, InputError, ".yaml"),
        ("genome", Genome.from_json, InputError, ".json"),
    ]


TEXT_LOADERS = _text_loaders()
IDS = [t[0] for t in TEXT_LOADERS]


def _refused_or_loaded(loader, error, path):
    """The promise: a valid object, or ``error`` in one line naming the file; nothing else, nothing written."""
    before = sorted(os.listdir(path.parent))
    try:
        loader(path)
    except error as err:
        assert "\n" not in str(err) and str(path) in str(err)
        return err
    finally:
        assert sorted(os.listdir(path.parent)) == before
    return None


@pytest.mark.parametrize("name, loader, error, suffix", TEXT_LOADERS, ids=IDS)
@FAST
@given(data=st.binary(max_size=400))
def test_random_bytes_are_loaded_or_refused_in_one_line(tmp_path, name, loader, error, suffix, data):
    _refused_or_loaded(loader, error, _file(tmp_path, "f" + suffix, data))


@pytest.mark.parametrize("name, loader, error, suffix", TEXT_LOADERS, ids=IDS)
@FAST
@given(text=st.text(max_size=300))
def test_random_text_is_loaded_or_refused_in_one_line(tmp_path, name, loader, error, suffix, text):
    _refused_or_loaded(loader, error, _file(tmp_path, "f" + suffix, text.encode("utf-8")))


def _valid_files():
    with open(GENOME, "rb") as fh:
        genome = fh.read()
    with open(os.path.join(MAPS, "furnished.yaml"), "rb") as fh:
        room = fh.read()
    return [("grid map", load_map, InputError, ".yaml", room), ("room", load_room, InputError, ".yaml", room),
            ("genome", Genome.from_json, InputError, ".json", genome)]


VALID = _valid_files()


@pytest.mark.parametrize("name, loader, error, suffix, good", VALID, ids=[v[0] for v in VALID])
@FAST
@given(cut=st.floats(0, 1), flip=st.integers(0, 255))
def test_truncated_or_damaged_valid_files_are_loaded_or_refused(tmp_path, name, loader, error, suffix, good, cut,
                                                                flip):
    n = int(cut * len(good))
    _refused_or_loaded(loader, error, _file(tmp_path, "cut" + suffix, good[:n]))
    damaged = good[:n] + bytes([flip]) + good[n + 1:]
    _refused_or_loaded(loader, error, _file(tmp_path, "flip" + suffix, damaged))


@pytest.mark.parametrize("name, loader, error, suffix, good", VALID, ids=[v[0] for v in VALID])
@pytest.mark.parametrize("encoding", ["utf-16", "utf-32", "cp1252"])
def test_a_file_in_another_encoding_is_refused_as_not_utf8(tmp_path, name, loader, error, suffix, good, encoding):
    text = good.decode("utf-8").replace("name:", "name: Küche ", 1).replace('"beta"', '"beta" ', 1)
    text = text.replace("{", '{"meta": {"room": "Küche"}, ', 1) if suffix == ".json" else text
    err = _refused_or_loaded(loader, error, _file(tmp_path, "enc" + suffix, text.encode(encoding)))
    assert err is not None and "UTF-8" in str(err)


@pytest.mark.parametrize("name, loader, error, suffix", TEXT_LOADERS, ids=IDS)
@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 5000, 200_000])
def test_deep_nesting_is_refused_without_recursion(tmp_path, name, loader, error, suffix, depth):
    body = "[" * depth + "]" * depth
    text = f"name: {body}\n" if suffix == ".yaml" else '{"beta": ' + body + "}"
    err = _refused_or_loaded(loader, error, _file(tmp_path, "deep" + suffix, text.encode()))
    assert err is not None and ("nested" in str(err) or "nesting" in str(err) or "limit" in str(err))


BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi")) + "description: *i\n"


@pytest.mark.parametrize("loader, error", [(load_map, InputError), (load_room, InputError),
                                           (SimConfig.from_yaml, InputError)], ids=["grid map", "room", "config"])
def test_a_yaml_alias_bomb_is_refused_before_it_expands(tmp_path, loader, error):
    t0 = time.perf_counter()
    err = _refused_or_loaded(loader, error, _file(tmp_path, "bomb.yaml", BOMB.encode()))
    assert err is not None and "aliases" in str(err)
    assert time.perf_counter() - t0 < 5  # 9**9 strings had it expanded: not a speed figure, a hang guard


@pytest.mark.parametrize("loader, error", [(load_map, InputError), (load_room, InputError)], ids=["grid", "room"])
def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path, loader, error):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as fh:
        fh.truncate(50 * 1024**2)  # sparse: 50 MB that costs no disk
    err = _refused_or_loaded(loader, error, path)
    assert err is not None and "limit" in str(err)


@pytest.mark.parametrize("loader, error", [(load_map, InputError), (load_room, InputError)], ids=["grid", "room"])
@pytest.mark.parametrize("kind", ["device", "fifo", "folder", "missing"])
def test_a_path_that_is_not_a_regular_file_is_refused(tmp_path, loader, error, kind):
    path = {"device": "/dev/zero", "fifo": str(tmp_path / "fifo"), "folder": str(tmp_path),
            "missing": str(tmp_path / "nothing.yaml")}[kind]
    if kind == "fifo":
        os.mkfifo(path)  # opening it for reading would wait for a writer
    with pytest.raises(error, match="not a regular file|cannot read"):
        loader(path)


# ---------------------------------------------------------------- numbers


def yaml_number(v) -> str:
    """``v`` as YAML 1.1 reads it back as a number (its floats need a dot; .inf and .nan are spelled so)."""
    if isinstance(v, int):
        return str(v)
    if math.isnan(v):
        return ".nan"
    if math.isinf(v):
        return ".inf" if v > 0 else "-.inf"
    return f"{v:.17e}"



@FAST
@given(value=st.one_of(st.floats(), st.integers(min_value=-10**400, max_value=10**400),
                       st.sampled_from(["1e308", "1.0e+308", ".inf", "-.inf", ".nan", "1e-320", "0x7fffffff"])))
def test_extreme_cell_sizes_are_loaded_or_refused(tmp_path, value):
    with open(os.path.join(MAPS, "empty_room.yaml")) as fh:
        text = fh.read()
    text = "\n".join(line for line in text.splitlines() if not line.startswith("cell_size"))
    shown = value if isinstance(value, str) else yaml_number(value)
    path = _file(tmp_path, "m.yaml", f"{text}\ncell_size: {shown}\n".encode())
    err = _refused_or_loaded(load_room, InputError, path)
    if err is None:
        assert 0.05 <= load_room(path).cell_size <= 10.0


def test_an_integer_of_ten_thousand_digits_is_refused(tmp_path):
    path = _file(tmp_path, "g.json", b'{"beta": ' + b"9" * 10_000 + b', "delta": 1, "proteins": []}')
    with pytest.raises(InputError, match="malformed JSON"):
        Genome.from_json(path)
    path = _file(tmp_path, "m.yaml", b"cell_size: " + b"9" * 10_000 + b"\n")
    with pytest.raises(InputError):
        load_room(path)


# ---------------------------------------------------------------- JSON


def _genome_dict():
    with open(GENOME) as fh:
        return json.load(fh)


@pytest.mark.parametrize("key", ["beta", "delta", "proteins"])
def test_a_duplicate_key_in_a_genome_is_refused(tmp_path, key):
    text = open(GENOME).read().replace("{", '{"' + key + '": ' + json.dumps(_genome_dict()[key]) + ", ", 1)
    with pytest.raises(InputError, match=f"duplicate key '{key}'"):
        Genome.from_json(_file(tmp_path, "dup.json", text.encode()))


@pytest.mark.parametrize("word, field", [("NaN", "beta"), ("Infinity", "beta"), ("-Infinity", "delta"),
                                         ("1e400", "beta")])
def test_non_finite_numbers_in_json_are_refused_naming_the_field(tmp_path, word, field):
    data = _genome_dict()
    data[field] = "X"
    text = json.dumps(data).replace('"X"', word)
    with pytest.raises(InputError) as err:
        Genome.from_json(_file(tmp_path, "nan.json", text.encode()))
    assert err.value.field == field and "finite" in str(err.value)


def test_a_genome_above_the_protein_limit_is_refused_before_it_is_built(tmp_path):
    data = _genome_dict()
    data["proteins"] = data["proteins"][:7] + [{"id": 1, "enh": 2, "inh": 3, "type": "regulatory"}] * 10_000
    with pytest.raises(InputError, match=f"more than the {MAX_PROTEINS}"):
        Genome.from_json(_file(tmp_path, "big.json", json.dumps(data).encode()))


@given(st.recursive(st.none() | st.booleans() | st.integers() | st.text(max_size=5),
                    lambda kids: st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=3), kids, max_size=3),
                    max_leaves=20))
@settings(max_examples=60, deadline=None)
def test_json_depth_matches_the_nesting_of_the_data(data):
    def depth(x):
        if isinstance(x, dict):
            return 1 + max((depth(v) for v in x.values()), default=0)
        if isinstance(x, list):
            return 1 + max((depth(v) for v in x), default=0)
        return 0
    assert json_depth(json.dumps(data)) == depth(data)
    assert parse_json(json.dumps(data), "<t>", error=InputError) == data


@given(st.text(max_size=200))
@settings(max_examples=60, deadline=None)
def test_the_readers_raise_only_the_callers_error(text):
    for parse in (parse_json, parse_yaml):
        try:
            parse(text, "<t>", error=InputError)
        except InputError as err:
            assert str(err).startswith("<t>: ") and "\n" not in str(err)


def test_read_text_drops_a_byte_order_mark_and_names_the_offset_of_a_bad_byte(tmp_path):
    assert read_text(_file(tmp_path, "bom.txt", b"\xef\xbb\xbfname: x"), error=InputError) == "name: x"
    with pytest.raises(InputError, match="byte 0xff at offset 3"):
        read_text(_file(tmp_path, "bad.txt", b"abc\xffdef"), error=InputError)


# ---------------------------------------------------------------- arrays


def _q_archive(tmp_path, **arrays):
    path = tmp_path / "q.npz"
    np.savez(path, **arrays)
    return path


def _header_only(path, shape, descr="<f8"):
    """A .npz whose member Q declares ``shape`` but holds 80 bytes."""
    with zipfile.ZipFile(path, "w") as z, z.open("Q.npy", "w") as fp:
        np.lib.format.write_array_header_2_0(fp, {"descr": descr, "fortran_order": False, "shape": shape})
        fp.write(b"\0" * 80)
    return path


def test_a_q_table_written_by_train_loads(tmp_path):
    q = np.random.default_rng(0).random((6561, 4))
    save_npz(tmp_path / "q.npz", Q=q)
    assert np.array_equal(load_q_table(tmp_path / "q.npz"), q)
    assert oct(os.stat(tmp_path / "q.npz").st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("make, words", [
    (lambda p: _q_archive(p, Q=np.zeros((6561, 4), complex)), "dtype complex128"),
    (lambda p: _q_archive(p, Q=np.zeros((6561, 4), "U3")), "dtype <U3"),
    (lambda p: _q_archive(p, Q=np.zeros((6561, 4), "S3")), "dtype |S3"),
    (lambda p: _q_archive(p, Q=np.zeros((6561, 3))), "shape (6561, 3)"),
    (lambda p: _q_archive(p, q=np.zeros((6561, 4))), "no array 'Q'"),
    (lambda p: _q_archive(p, Q=np.full((6561, 4), np.nan)), "NaN"),
    (lambda p: _header_only(p / "h.npz", (10**10,)), "byte limit"),
    (lambda p: _header_only(p / "h.npz", (6561, 4)), "truncated"),
    (lambda p: _header_only(p / "h.npz", (6561, 4), "|O"), "dtype object"),
    (lambda p: _file(p, "e.npz", b""), "empty"),
    (lambda p: _file(p, "t.npz", b"Q: not an archive\n"), "not a .npz"),
])
def test_a_bad_q_table_is_refused_in_one_line(tmp_path, make, words):
    path = make(tmp_path)
    with pytest.raises(InputError) as err:
        load_q_table(path)
    assert words in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


@FAST
@given(cut=st.floats(0, 1), flip=st.integers(0, 255))
def test_truncated_or_damaged_q_tables_are_loaded_or_refused(tmp_path, cut, flip):
    path = tmp_path / "good.npz"
    if not path.exists():
        save_npz(path, Q=np.arange(6561 * 4, dtype=float).reshape(6561, 4))
    good = path.read_bytes()
    n = int(cut * len(good))
    _refused_or_loaded(load_q_table, InputError, _file(tmp_path, "cut.npz", good[:n]))
    _refused_or_loaded(load_q_table, InputError, _file(tmp_path, "flip.npz", good[:n] + bytes([flip]) + good[n + 1:]))


@FAST
@given(data=st.binary(max_size=2000))
def test_random_bytes_are_not_a_q_table_or_a_sensor_log(tmp_path, data):
    _refused_or_loaded(load_q_table, InputError, _file(tmp_path, "r.npz", data))
    _refused_or_loaded(load_log, InputError, _file(tmp_path, "r.npz", data))


@pytest.mark.parametrize("loader, error, text", [
    (load_map, InputError, "wrap: true\nwrap: false\n"),
    (load_room, InputError, "cell_size: 0.4\ncell_size: 9.0\n"),
    (SimConfig.from_yaml, InputError, "robot: {radius: 0.17, radius: 0.3}\n"),
])
def test_a_duplicate_key_in_yaml_is_refused(tmp_path, loader, error, text):
    with pytest.raises(error, match="duplicate key"):
        loader(_file(tmp_path, "dup.yaml", text.encode()))


def test_a_q_table_may_be_a_plain_npy_checked_the_same_way(tmp_path):
    q = np.random.default_rng(1).random((6561, 4))
    np.save(tmp_path / "q.npy", q)
    assert np.array_equal(load_q_table(tmp_path / "q.npy"), q)
    np.save(tmp_path / "c.npy", q.astype(complex))
    with pytest.raises(InputError, match="complex128"):
        load_q_table(tmp_path / "c.npy")
    with open(tmp_path / "big.npy", "wb") as fh:
        np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (10**10,)})
    with pytest.raises(InputError, match="byte limit"):
        load_q_table(tmp_path / "big.npy")
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(InputError):
        load_q_table(tmp_path / "fifo")


@pytest.mark.parametrize("text, field, words", [
    ("dt: 1.0e-9\n", "substeps", "physics steps per second"),
    ("dt: 5.0\n", "dt", "(0, 1]"),
    ("dirt: {pixels_per_cell: 100000}\n", "dirt.pixels_per_cell", "[1, 200]"),
    ("robot: {fan_angles_deg: [" + ", ".join(["0.0"] * 5000) + "]}\n", "robot.fan_angles_deg", "1 to 1080"),
    ("control_hz: .inf\n", "control_hz", "finite"),
])
def test_a_config_asking_for_an_absurd_budget_is_refused_before_the_run(tmp_path, text, field, words):
    with pytest.raises(InputError) as err:
        SimConfig.from_yaml(str(_file(tmp_path, "c.yaml", text.encode())))
    assert err.value.field == field and words in str(err.value)


def _patched_zip(path, *, method: int | None = None, encrypted: bool = False):
    """A Q-table archive whose member claims compression ``method`` or encryption, in both zip headers."""
    import struct

    save_npz(path, Q=np.zeros((6561, 4)))
    data = bytearray(path.read_bytes())
    central = data.rfind(b"PK\x01\x02")
    for flags_at, method_at in ((6, 8), (central + 8, central + 10)):
        if method is not None:
            struct.pack_into("<H", data, method_at, method)
        if encrypted:
            struct.pack_into("<H", data, flags_at, struct.unpack_from("<H", data, flags_at)[0] | 1)
    path.write_bytes(bytes(data))
    return path


@pytest.mark.parametrize("kind, words", [("method", "compression method 99"), ("encrypted", "is encrypted")])
def test_an_archive_member_with_an_unknown_method_or_a_password_is_refused(tmp_path, kind, words):
    path = _patched_zip(tmp_path / "q.npz", method=99 if kind == "method" else None, encrypted=kind == "encrypted")
    for loader in (load_q_table, load_log):
        with pytest.raises(InputError) as err:
            loader(path)
        assert words in str(err.value) and str(path) in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("text, field, near", [
    ("cell_sise: 0.5\n", "cell_sise", "cell_size"),
    ("start: {x: 2.0, y: 0.6, thetta: 90}\n", "start.thetta", "theta"),
    ("obstacles: [{type: circle, x: 1, y: 1, r: 0.2, radius: 0.3}]\n", "obstacles[0].radius", None),
    ("obstacles: [{type: rect, x: 1, y: 1, w: 0.2, h: 0.3, angel: 5}]\n", "obstacles[0].angel", "angle"),
    ("movers: [{name: cat, shape: disc, r: 0.1, wandr: {region: [1, 1, 2, 2], speed: 0.3}}]\n", "movers[0].wandr",
     "wander"),
    ("7: x\n", "7", None),
])
def test_an_unknown_key_in_a_map_is_refused_naming_the_nearest_known_one(tmp_path, text, field, near):
    with open(os.path.join(MAPS, "empty_room.yaml")) as fh:
        base = "".join(line for line in fh if not line.startswith("start"))
    path = _file(tmp_path, "m.yaml", (base + text).encode())
    with pytest.raises(InputError) as err:
        load_room(path)
    assert err.value.field == field and "unknown field" in str(err.value)
    assert (f"did you mean {near!r}" in str(err.value)) if near else "did you mean" not in str(err.value)
