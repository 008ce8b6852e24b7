"""Files: TP models and designs as JSON (formats ``tpkit.tp_model`` and ``tpkit.design``).

Every file starts with its ``format`` and ``version``; floats are written in their shortest exact
form and read back to the same bits. The Rust crate reads and writes the same files
(``tpkit::io``).
"""
from __future__ import annotations

import numpy as np

from . import _tpkit
from .core import TPModel
from .lmi import Synthesis
from .options import LmiStatus


def load(path):
    """Reads a TP model or a design written by ``save``.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    TPModel or Synthesis
        Whichever the file holds. A design comes back unbound: :meth:`Synthesis.bind` it to
        its model (the fingerprint is checked).

    Raises
    ------
    TpkitError
        When the file cannot be read, is not a tpkit file, or is newer than this version reads.

    Examples
    --------
    >>> import os, tempfile, tpkit
    >>> tp = tpkit.transform(lambda p: [[1.0 + p[0] * p[1]]], [(0, 1), (0, 1)], 5)
    >>> path = os.path.join(tempfile.mkdtemp(), "tp.json")
    >>> tp.save(path)
    >>> bool((tpkit.load(path).core == tp.core).all())
    True
    """
    got = _tpkit.load(str(path))
    if isinstance(got, _tpkit.TPModel):
        return TPModel(got)
    (fingerprint, status, message, pairs), ctrl, obs, info, c = got
    model_info = None if info is None else {"ranks": list(info[0]), "grid": list(info[1]), "hull": info[2]}
    return Synthesis(status=LmiStatus(status), message=message, controller=ctrl, observer=obs, fingerprint=fingerprint,
                     pairs=pairs, failed_part=None, C=None if c is None else np.asarray(c, dtype=float), model_info=model_info)


__all__ = ["load"]
