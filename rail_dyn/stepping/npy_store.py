"""Output arrays of a known final size, written to ``.npy`` files block by block: a long run's
outputs on disk instead of in memory (``Simulation.run(store=...)``, ``rail-dyn simulate``).

Each array is one ``.npy`` file (the header first, then the rows as they come, plain writes:
no mapping, so memory stays at one block); once complete the files are opened read-only as
memory maps, and an ``.npz`` is the same files zipped (``write_npz``), streamed from disk.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

__all__ = ["NpyStore", "write_npz"]


class NpyStore:
    """``total`` rows of each array of ``first`` (a block: arrays with a leading sample
    axis) in ``directory``, appended with :meth:`append`, opened with :meth:`arrays`."""

    def __init__(self, directory: str | Path, first: dict, total: int):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.total = total
        self.rows = 0
        self._files = {}
        for k, v in first.items():
            v = np.asarray(v)
            f = open(self.dir / f"{k}.npy", "wb")
            header = {"descr": np.lib.format.dtype_to_descr(v.dtype), "fortran_order": False,
                      "shape": (total,) + v.shape[1:]}
            np.lib.format.write_array_header_2_0(f, header)
            self._files[k] = f
        self.append(first)

    def append(self, block: dict) -> None:
        n = None
        for k, f in self._files.items():
            v = np.ascontiguousarray(block[k])
            n = v.shape[0] if n is None else n
            f.write(v.tobytes())
        self.rows += n or 0
        if self.rows > self.total:
            raise RuntimeError(f"NpyStore: {self.rows} rows written, {self.total} expected")

    def arrays(self) -> dict:
        """Close the files (all rows written) and open them read-only as memory maps."""
        for f in self._files.values():
            f.close()
        if self.rows != self.total:
            raise RuntimeError(f"NpyStore: {self.rows} rows written, {self.total} expected")
        return {k: np.load(self.dir / f"{k}.npy", mmap_mode="r") for k in self._files}


def write_npz(path: str | Path, data: dict) -> None:
    """An ``.npz`` (deflated, as ``np.savez_compressed``) of ``data``: arrays that are memory
    maps of ``.npy`` files are copied from their files in pieces, the others written whole.
    As ``np.savez``, ``.npz`` is appended to a name without it."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for k, v in data.items():
            src = getattr(v, "filename", None)
            if src is not None:
                zf.write(src, arcname=f"{k}.npy")
            else:
                with zf.open(f"{k}.npy", "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(v), allow_pickle=False)
