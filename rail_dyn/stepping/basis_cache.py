"""The modal basis of a track window cached on disk, so that a second run skips the dense
eigendecomposition (1.3-3 s for the paper's 20-sleeper window, a minute at 80).

A file per basis, named by a SHA-1 of everything the decomposition depends on (the window's
M, C, K, the cut-off, the residual zone, the mirror option) and of :data:`FORMAT`; written
atomically (temporary file, then rename), so a killed run never leaves a half file. Any file
that does not load is recomputed and replaced. Safe to delete at any time.

Where: ``$RAIL_DYN_CACHE`` if set (``off``: no disk cache), else ``$XDG_CACHE_HOME/rail_dyn``,
else ``~/.cache/rail_dyn``. A cache that cannot be written (read-only home) is skipped.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import scipy.sparse as sp

from .modal_track import ModalBasis, _Family

__all__ = ["cache_dir", "load_or_compute", "FORMAT"]

#: bump when ModalBasis or _Family change what they hold
FORMAT = 1
_FAMILY_DENSE = ("Phi", "Xt", "Cq", "s", "real", "w2", "Q")
_FAMILY_SPARSE = ("T", "M")


def cache_dir() -> Optional[Path]:
    env = os.environ.get("RAIL_DYN_CACHE")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "none") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rail_dyn"


def _save(path: Path, b: ModalBasis) -> None:
    arrays = {"s": b.s, "weight": b.weight, "zone": b.zone,
              "n_sym": np.array(-1 if b.n_sym is None else b.n_sym),
              "n_undamped": np.array(b.n_undamped),
              "cutoff_hz": np.array(np.nan if b.cutoff_hz is None else b.cutoff_hz),
              "n_families": np.array(len(b.families))}
    if b.R is not None:
        arrays["R"] = b.R
    for i, f in enumerate(b.families):
        for name in _FAMILY_DENSE:
            arrays[f"f{i}.{name}"] = getattr(f, name)
        for name in _FAMILY_SPARSE:
            A = getattr(f, name).tocsr()
            arrays[f"f{i}.{name}.data"] = A.data
            arrays[f"f{i}.{name}.indices"] = A.indices
            arrays[f"f{i}.{name}.indptr"] = A.indptr
            arrays[f"f{i}.{name}.shape"] = np.array(A.shape)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _load(path: Path) -> ModalBasis:
    with np.load(path, allow_pickle=False) as z:
        fams = []
        for i in range(int(z["n_families"])):
            dense = {name: z[f"f{i}.{name}"] for name in _FAMILY_DENSE}
            sparse = {name: sp.csr_matrix((z[f"f{i}.{name}.data"], z[f"f{i}.{name}.indices"],
                                           z[f"f{i}.{name}.indptr"]),
                                          shape=tuple(z[f"f{i}.{name}.shape"]))
                      for name in _FAMILY_SPARSE}
            fams.append(_Family(**dense, **sparse))
        n_sym = int(z["n_sym"])
        cutoff = float(z["cutoff_hz"])
        return ModalBasis(s=z["s"], weight=z["weight"], families=fams,
                          n_sym=None if n_sym < 0 else n_sym, zone=z["zone"],
                          R=z["R"] if "R" in z.files else None,
                          n_undamped=int(z["n_undamped"]),
                          cutoff_hz=None if np.isnan(cutoff) else cutoff)


def load_or_compute(key: str, compute: Callable[[], ModalBasis]) -> ModalBasis:
    """The basis of ``key`` (a hex digest of its inputs) from the disk cache, or computed
    and stored there."""
    d = cache_dir()
    if d is None:
        return compute()
    path = d / f"modal-basis-v{FORMAT}-{key}.npz"
    if path.exists():
        try:
            return _load(path)
        except Exception:  # noqa: BLE001 - a damaged or foreign file: recompute it
            pass
    basis = compute()
    try:
        _save(path, basis)
    except OSError:
        pass  # a read-only or full cache: run without it
    return basis
