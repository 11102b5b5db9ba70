"""Named arrays as npz bytes for a database BLOB, and back, exactly and without pickle.

The npz is written member by member (`np.lib.format.write_array`, pickle refused) rather than
through `np.savez(**arrays)`, whose own parameters (`file`, `allow_pickle`) would collide with
arrays of those names. Reading bounds the bytes twice: the BLOB itself (checked by the store
before it is fetched) and the members' uncompressed sizes (a small deflated member could
otherwise expand without limit).
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Mapping

import numpy as np

from ..files import describe_size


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
            bad = [info.filename for info in infos if not info.filename.endswith(".npy")]
            if bad:
                raise ValueError(f"not an array file: {bad[0]!r}")
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return {name: npz[name] for name in npz.files}
    except (zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise ValueError(f"not npz data ({exc})") from None
    except (OSError, EOFError, KeyError) as exc:
        raise ValueError(f"damaged npz data ({type(exc).__name__}: {exc})") from None
