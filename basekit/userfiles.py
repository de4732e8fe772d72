"""Safe readers for the files a user hands the project (maps, genomes, configs, checkpoints, arrays).

Every reader checks a size before it reads or allocates, and turns every way
a hostile or damaged file can fail into one error naming the file (and the
field): ``error(message, source, field)``, where ``error`` is the caller's
input-error class, so each package keeps raising its own type. The limits
and their reasons are listed in docs/LIMITS.md.
"""

from __future__ import annotations

import difflib
import json
import math
import os
import re
import stat
import zipfile
import zlib
from collections.abc import Callable
from typing import Any

import numpy as np
import yaml

ErrorType = Callable[..., Exception]
"""The caller's input-error class (or a factory), raised as ``error(message, source, field)``."""

MAX_TEXT_BYTES = 1024**2
"""JSON and text files (genomes, checkpoints have their own): a real genome is 2 kB."""
MAX_YAML_BYTES = 128 * 1024
"""Maps and configs: the largest shipped map is 2 kB; YAML is slow to build (about 1 s for this much)."""
MAX_DEPTH = 32
"""Nesting of YAML/JSON collections: the deepest shipped file nests 5 levels."""
MAX_ARRAY_BYTES = 256 * 1024**2
"""Uncompressed array data in a .npy/.npz (a Q-table is 6561 x 4 float64, 210 kB)."""
NUMERIC_KINDS = "biuf"
"""dtype kinds an array file may hold: bool, signed and unsigned integers, real floats."""
ZIP_METHODS = {zipfile.ZIP_STORED: "stored", zipfile.ZIP_DEFLATED: "deflated"}
"""Compression methods an array archive's members may use: the two ``numpy.savez`` and ``savez_compressed`` write."""
_ZIP_ENCRYPTED = 0x1  # general purpose bit 0 of a zip member: the member is encrypted
_ZIP_ERRORS = (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError)
"""What zipfile and numpy raise for a damaged member (NotImplementedError: an unknown method; RuntimeError: a
password needed), so a member that slips past the checks below is still one line."""


def _describe(n: int) -> str:
    for unit, size in (("GiB", 1024**3), ("MiB", 1024**2), ("KiB", 1024)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} bytes"


def read_bytes(path: str | os.PathLike, *, error: ErrorType, limit: int = MAX_TEXT_BYTES,
               field: str | None = None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, the size checked before reading."""
    source = os.fspath(path)
    try:
        # Non-blocking, so that a FIFO is refused below instead of waiting for a writer.
        with os.fdopen(os.open(source, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0)), "rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise error("is not a regular file", source, field)
            if st.st_size > limit:
                raise error(f"is {_describe(st.st_size)}, more than the {_describe(limit)} limit", source, field)
            data = fh.read(limit + 1)  # a file that grows while read is caught too
    except OSError as err:
        raise error(f"cannot read file ({err.strerror or err})", source, field) from None
    if len(data) > limit:
        raise error(f"is more than the {_describe(limit)} limit", source, field)
    return data


def decode_text(data: bytes, source: str, *, error: ErrorType, field: str | None = None) -> str:
    """``data`` as UTF-8 text (a byte-order mark is dropped); anything else is refused."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise error(f"file is not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start})",
                    source, field) from None


def read_text(path: str | os.PathLike, *, error: ErrorType, limit: int = MAX_TEXT_BYTES,
              field: str | None = None) -> str:
    """A UTF-8 text file of at most ``limit`` bytes."""
    return decode_text(read_bytes(path, error=error, limit=limit, field=field), os.fspath(path),
                       error=error, field=field)


def check_known_keys(data: dict, known, source: str | None, where: str | None = None, *,
                     error: ErrorType) -> None:
    """Refuse a key of mapping ``data`` that is not in ``known``, naming it and the nearest known key.

    ``where`` is the mapping's own field (``start``, ``movers[0].wander``; None at the top level); a
    misspelt key would otherwise be ignored without a word and its setting lost.
    """
    names = [str(k) for k in known]
    for key in data:
        if key in known:
            continue
        shown = key if isinstance(key, str) else repr(key)
        near = difflib.get_close_matches(str(key), names, n=1, cutoff=0.6)
        hint = f"did you mean {near[0]!r}? " if near else ""
        raise error(f"unknown field ({hint}known: {', '.join(names)})", source,
                    f"{where}.{shown}" if where else shown)


def check_mapping(data, keys, source: str | None, where: str, *, error: ErrorType) -> None:
    """``data`` must be a mapping holding exactly ``keys``: not a mapping, an unknown key (named with the nearest
    known one, :func:`check_known_keys`) or a missing one is ``error`` naming ``where`` (and the key)."""
    if not isinstance(data, dict):
        raise error(f"must be a mapping, got {type(data).__name__}", source, where)
    check_known_keys(data, keys, source, where, error=error)
    for key in keys:
        if key not in data:
            raise error("missing", source, f"{where}.{key}")


# --------------------------------------------------------------------------- YAML


_YAML_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when installed: 10x faster


class _UniqueKeyLoader(_YAML_BASE):
    """The safe loader, refusing duplicate keys (the last of two would otherwise win without a word)."""

    def construct_mapping(self, node, deep=False):
        mapping = super().construct_mapping(node, deep)
        if len(mapping) != len(node.value):
            seen: set = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep)
                if key in seen:
                    raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}",
                                                            key_node.start_mark)
                seen.add(key)
        return mapping


def _check_events(text: str, max_depth: int) -> None:
    """Refuse aliases (so no alias bomb can expand) and deep nesting from the event stream, before any node is built."""
    depth = 0
    for event in yaml.parse(text, Loader=_YAML_BASE):
        if isinstance(event, yaml.AliasEvent):
            raise yaml.MarkedYAMLError(problem="aliases (*name) are not accepted", problem_mark=event.start_mark)
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            depth += 1
            if depth > max_depth:
                raise yaml.MarkedYAMLError(problem=f"nested more than {max_depth} levels deep",
                                           problem_mark=event.start_mark)
        elif isinstance(event, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
            depth -= 1


def parse_yaml(text: str, source: str, *, error: ErrorType, max_depth: int = MAX_DEPTH) -> Any:
    """``yaml.safe_load`` without aliases, duplicate keys or deep nesting; every failure is ``error``."""
    try:
        _check_events(text, max_depth)
        return yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as err:
        where = f" at line {err.problem_mark.line + 1}" if err.problem_mark is not None else ""
        # Python-object tags land here too: the safe loader refuses to build them.
        raise error(f"malformed YAML{where}: {err.problem or err.context or type(err).__name__}", source) from None
    except yaml.reader.ReaderError as err:
        raise error(f"malformed YAML: character #x{err.character:04x} at offset {err.position} is not allowed",
                    source) from None
    except yaml.YAMLError as err:
        raise error(f"malformed YAML: {str(err).splitlines()[0]}", source) from None
    except (ValueError, OverflowError) as err:  # e.g. an integer of more digits than Python converts
        raise error(f"malformed YAML: {str(err).splitlines()[0]}", source) from None


def read_yaml(path: str | os.PathLike, *, error: ErrorType, limit: int = MAX_YAML_BYTES) -> Any:
    """A size-limited UTF-8 YAML file, parsed by :func:`parse_yaml`."""
    source = os.fspath(path)
    return parse_yaml(read_text(source, error=error, limit=limit), source, error=error)


# --------------------------------------------------------------------------- JSON

_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)


def json_depth(text: str) -> int:
    """How deep the arrays and objects of JSON ``text`` nest (0 for a scalar), without recursion."""
    bare = _JSON_STRING.sub("", text).encode("utf-8", "replace")
    codes = np.frombuffer(bare, dtype=np.uint8)
    steps = np.isin(codes, (ord("["), ord("{"))).astype(np.int32) - np.isin(codes, (ord("]"), ord("}")))
    return int(np.cumsum(steps).max(initial=0))


class _Refused(Exception):
    """Raised inside the JSON hooks; turned into the caller's error with the file named."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict:
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set = set()
        dup = next(k for k, _ in pairs if k in seen or seen.add(k))
        raise _Refused(f"duplicate key {dup!r}")
    return out


def first_nonfinite(data: Any, where: str = "") -> tuple[str, float] | None:
    """(dotted path, value) of the first NaN or infinite float in parsed JSON/YAML data, else None."""
    if isinstance(data, float):
        return None if math.isfinite(data) else (where, data)
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        found = first_nonfinite(value, f"{where}[{key}]" if isinstance(key, int) else
                                f"{where}.{key}" if where else str(key))
        if found:
            return found
    return None


def parse_json(text: str, source: str, *, error: ErrorType, max_depth: int = MAX_DEPTH,
               field: str | None = None) -> Any:
    """JSON with duplicate keys, NaN/Infinity (and numbers that overflow to it) and deep nesting refused.

    A non-finite number is refused naming where it is (``beta``, ``runs[0].fitness``).
    """
    depth = json_depth(text)
    if depth > max_depth:
        raise error(f"nested {depth} levels deep, more than the {max_depth} allowed", source, field)

    try:
        data = json.loads(text, object_pairs_hook=_unique_keys)
    except _Refused as err:
        raise error(str(err), source, field) from None
    except json.JSONDecodeError as err:
        raise error(f"malformed JSON ({err.msg} at line {err.lineno})", source, field) from None
    except (ValueError, RecursionError) as err:  # integers of more digits than Python converts
        raise error(f"malformed JSON ({str(err).splitlines()[0]})", source, field) from None
    bad = first_nonfinite(data)
    if bad:
        where = ".".join(p for p in (field, bad[0]) if p) or None
        raise error(f"must be a finite number, got {bad[1]}", source, where)
    return data


def read_json(path: str | os.PathLike, *, error: ErrorType, limit: int = MAX_TEXT_BYTES,
              field: str | None = None) -> Any:
    """A size-limited UTF-8 JSON file, parsed by :func:`parse_json`."""
    source = os.fspath(path)
    return parse_json(read_text(source, error=error, limit=limit, field=field), source, error=error, field=field)


# --------------------------------------------------------------------------- arrays


def _npy_header(fp, name: str, data_bytes: int, source: str, error: ErrorType, limit: int,
                kinds: str) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype from a .npy header, checked against ``kinds``, ``limit`` and the bytes that follow."""
    try:
        version = np.lib.format.read_magic(fp)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fp)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fp)
        else:
            raise ValueError(f"unsupported .npy format version {version}")
        header_bytes = fp.tell()
    except _ZIP_ERRORS as err:
        raise error(f"cannot read the array's header ({str(err).splitlines()[0]})", source, name) from None
    if dtype.hasobject or dtype.kind not in kinds or dtype.fields is not None:
        raise error(f"has dtype {dtype}; only real numbers (bool, int, float) are accepted", source, name)
    declared = math.prod(shape) * dtype.itemsize
    if declared > limit:
        raise error(f"declares shape {shape} ({declared} bytes), more than the {limit} byte limit", source, name)
    if declared > data_bytes - header_bytes:
        raise error(f"declares shape {shape} ({declared} bytes) but holds only {data_bytes - header_bytes} "
                    "bytes of data: truncated", source, name)
    return tuple(shape), dtype


class ArrayArchive:
    """A checked ``.npz``: every member's header read (dtype, shape, size) before any array is.

    Use :func:`open_arrays`; ``headers`` maps member name to (shape, dtype),
    :meth:`read` loads one member (``allow_pickle=False``).
    """

    def __init__(self, npz, headers: dict[str, tuple[tuple[int, ...], np.dtype]], source: str, error: ErrorType):
        self._npz = npz
        self.headers = headers
        self.source = source
        self._error = error

    def read(self, name: str) -> np.ndarray:
        """Member ``name`` as an array; a damaged member is ``error`` naming it."""
        if name not in self.headers:
            raise self._error(f"missing (found {', '.join(sorted(self.headers)) or 'no arrays'})", self.source, name)
        try:
            return self._npz[name]
        except _ZIP_ERRORS as err:
            raise self._error(f"cannot read the array ({str(err).splitlines()[0]})", self.source, name) from None

    def close(self) -> None:
        self._npz.close()

    def __enter__(self) -> ArrayArchive:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_arrays(path: str | os.PathLike, *, error: ErrorType, limit: int = MAX_ARRAY_BYTES,
                kinds: str = NUMERIC_KINDS) -> ArrayArchive:
    """Open a ``.npz`` whose members are all real-number ``.npy`` arrays of ``limit`` bytes in total at most."""
    source = os.fspath(path)
    try:
        size = os.path.getsize(source)
        is_zip = size > 0 and zipfile.is_zipfile(source)
    except OSError as err:
        raise error(f"cannot read file ({err.strerror or err})", source) from None
    if size == 0:
        raise error("is empty, not a .npz archive", source)
    if not is_zip:
        raise error("is not a .npz (zip) archive", source)
    try:
        npz = np.load(source, allow_pickle=False)
    except OSError as err:
        raise error(f"cannot read file ({err.strerror or err})", source) from None
    except _ZIP_ERRORS as err:
        raise error(f"is not a readable .npz: damaged or truncated ({str(err).splitlines()[0]})", source) from None
    try:
        headers = _member_headers(npz, source, error, limit, kinds)
    except BaseException:
        npz.close()
        raise
    return ArrayArchive(npz, headers, source, error)


def _member_headers(npz, source: str, error: ErrorType, limit: int, kinds: str) -> dict:
    infos = {}
    for info in npz.zip.infolist():
        if not info.filename.endswith(".npy"):
            raise error("unexpected member (an array archive holds only .npy arrays)", source, info.filename)
        if info.flag_bits & _ZIP_ENCRYPTED:
            raise error("is encrypted; an array archive holds plain members", source, info.filename)
        if info.compress_type not in ZIP_METHODS:
            raise error(f"uses compression method {info.compress_type}; an array archive's members are "
                        f"{' or '.join(ZIP_METHODS.values())}", source, info.filename)
        infos[info.filename[:-4]] = info
    total = sum(info.file_size for info in infos.values())
    if total > limit:
        raise error(f"declares {total} bytes uncompressed, more than the {limit} byte limit", source)
    headers = {}
    for name in sorted(infos):
        try:
            with npz.zip.open(infos[name]) as fp:
                headers[name] = _npy_header(fp, name, infos[name].file_size, source, error, limit, kinds)
        except _ZIP_ERRORS as err:
            raise error(f"cannot read the array's header ({str(err).splitlines()[0]})", source, name) from None
    return headers


def is_npy(path: str | os.PathLike) -> bool:
    """Whether ``path`` starts like a ``.npy`` file (False for anything unreadable; a FIFO is not waited on)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError:
        return False
    try:
        return os.fstat(fd).st_size >= 6 and os.read(fd, 6) == b"\x93NUMPY"
    except OSError:
        return False
    finally:
        os.close(fd)


def load_array(path: str | os.PathLike, *, error: ErrorType, limit: int = MAX_ARRAY_BYTES,
               kinds: str = NUMERIC_KINDS) -> np.ndarray:
    """A single real-number ``.npy`` array, its header checked before the data is read."""
    source = os.fspath(path)
    try:
        fp = open(source, "rb")
    except OSError as err:
        raise error(f"cannot read file ({err.strerror or err})", source) from None
    with fp:
        size = os.fstat(fp.fileno()).st_size
        if size == 0:
            raise error("is empty, not a .npy array", source)
        _npy_header(fp, None, size, source, error, limit, kinds)
        fp.seek(0)
        try:
            return np.load(fp, allow_pickle=False)
        except (OSError, ValueError, EOFError) as err:
            raise error(f"is not a readable .npy array ({str(err).splitlines()[0]})", source) from None
