"""Named arrays as npz bytes for a database BLOB, and back, exactly and without pickle.

The npz is written member by member (`np.lib.format.write_array`, pickle refused) rather than
through `np.savez(**arrays)`, whose own parameters (`file`, `allow_pickle`) would collide with
arrays of those names. Reading bounds the bytes three times: the BLOB itself (checked by the store
before it is fetched), the members' uncompressed sizes (no more than the BLOB: members are stored,
so a small deflated member that would expand a thousandfold is refused), and each member's npy header
(the shape it claims must fit the bytes it holds: numpy would allocate it first).
"""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Mapping

import numpy as np

from .errors import one_line
from .files import describe_size


def pack_arrays(arrays: Mapping[str, np.ndarray]) -> bytes:
    """The npz bytes of `arrays`; ValueError for a name that is not a non-empty string or an object array."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for name, value in arrays.items():
            if not isinstance(name, str) or not name:
                raise ValueError(f"array names must be non-empty strings (got {name!r})")
            array = np.asarray(value)
            if array.dtype.hasobject:
                raise ValueError(f"array {name!r} holds Python objects ({array.dtype}); only plain dtypes are stored")
            with zf.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, array, allow_pickle=False)
    return buf.getvalue()


def unpack_arrays(data: bytes, limit: int) -> dict[str, np.ndarray]:
    """The arrays of npz bytes (allow_pickle=False); ValueError with a one-line reason if they do not load."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as zf:
            infos = zf.infolist()
            total = sum(info.file_size for info in infos)
            if total > limit:
                raise ValueError(f"its arrays hold {total} bytes, over the {describe_size(limit)} limit")
            if total > len(data):  # `pack_arrays` stores, never deflates: what unpacks is inside the bytes
                raise ValueError(
                    f"its arrays would inflate {len(data):,} bytes to {total:,}: not stored as this program stores them"
                )
            bad = [info.filename for info in infos if not info.filename.endswith(".npy")]
            if bad:
                raise ValueError(f"not an array file: {bad[0]!r}")
            for info in infos:
                _check_header(zf, info)
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except (zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise ValueError(f"not npz data ({exc})") from None
    except (OSError, EOFError, KeyError) as exc:
        raise ValueError(f"damaged npz data ({type(exc).__name__}: {exc})") from None


_HEADER_READERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


def _check_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo) -> None:
    """A member's npy header must describe plain data that its own bytes hold: numpy would otherwise
    allocate whatever shape the header claims (terabytes) before finding the data missing."""
    with zf.open(info) as member:
        try:
            version = np.lib.format.read_magic(member)
            if version not in _HEADER_READERS:
                raise ValueError(f"npy format version {version[0]}.{version[1]} is not one this program writes")
            shape, _, dtype = _HEADER_READERS[version](member)
        except ValueError as exc:
            raise ValueError(f"{info.filename}: not an npy header ({one_line(exc)})") from None
        header = member.tell()
    if dtype.hasobject:
        raise ValueError(f"{info.filename}: holds Python objects ({dtype}); only plain dtypes are stored")
    claimed = math.prod(shape) * dtype.itemsize
    if header + claimed > info.file_size:
        raise ValueError(
            f"{info.filename}: its header claims shape {shape} of {dtype} ({claimed:,} bytes), "
            f"but it holds {info.file_size - header:,}"
        )
