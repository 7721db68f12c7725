"""Checks of user options, done before any work: a bad option is an :class:`OptionError` that
names the option and says what it must be, never a traceback after a long run.

Every command (``meccano mesh``, ``batch``, ``check``, ...) and :func:`meccano.batch` check their
options with these functions first.
"""
from __future__ import annotations

import math
import numbers
import os
from pathlib import Path

from ._core import MeccanoError

#: Tetrahedral mesh formats meccano writes, by file ending (meshio underneath).
MESH_OUTPUT_FORMATS = {".vtu": "VTU (ParaView)", ".vtk": "legacy VTK", ".msh": "Gmsh MSH 2.2", ".mesh": "MEDIT"}
#: Surface formats meccano reads and writes, by file ending.
SURFACE_FORMATS = (".obj", ".stl", ".ply", ".off", ".vtk", ".vtu")
#: Bounds of the refinement levels (the forest's level cap; 3 bisections halve h).
MAX_LEVEL = 30


class OptionError(MeccanoError, ValueError):
    """An option has a value meccano cannot use (the message names the option)."""


def _real(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def positive(name: str, x, *, allow_none: bool = True):
    """x > 0 and finite (None passes when allowed)."""
    if x is None and allow_none:
        return x
    if not (_real(x) and math.isfinite(x) and x > 0):
        raise OptionError(f"{name} must be a positive finite number, got {x!r}")
    return x


def non_negative(name: str, x):
    if not (_real(x) and math.isfinite(x) and x >= 0):
        raise OptionError(f"{name} must be a finite number >= 0, got {x!r}")
    return x


def integer_in(name: str, x, lo: int, hi: int | None = None):
    ok = isinstance(x, numbers.Integral) and not isinstance(x, bool) and x >= lo and (hi is None or x <= hi)
    if not ok:
        span = f"from {lo} to {hi}" if hi is not None else f">= {lo}"
        raise OptionError(f"{name} must be an integer {span}, got {x!r}")
    return x


def at_least(name: str, x, lo: float):
    if not (_real(x) and math.isfinite(x) and x >= lo):
        raise OptionError(f"{name} must be a finite number >= {lo:g}, got {x!r}")
    return x


def finite_point(name: str, p):
    if p is None:
        return p
    if len(p) != 3 or not all(_real(c) and math.isfinite(c) for c in p):
        raise OptionError(f"{name} must be three finite numbers, got {p!r}")
    return p


def input_file(name: str, path, suffixes=None) -> Path:
    """An existing, readable file, with one of ``suffixes`` (any ending when None)."""
    path = Path(path)
    if not path.is_file():
        raise OptionError(f"{name} {path}: no such file")
    if not os.access(path, os.R_OK):
        raise OptionError(f"{name} {path}: not readable")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise OptionError(f"{name} {path}: unknown format {path.suffix.lower() or '(no ending)'!r}; "
                          f"meccano reads {', '.join(suffixes)}")
    return path


def output_folder(name: str, folder) -> Path:
    """A folder meccano can write into: created if missing; an error if that fails (a file in
    the way, no permission) or if it is not writable."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OptionError(f"{name}: cannot create the folder {folder} ({e.strerror or e})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OptionError(f"{name}: the folder {folder} is not writable")
    return folder


def output_file(name: str, path, formats=None, *, inputs=()) -> Path:
    """An output file: its ending one of ``formats`` (a dict ending -> description, or a list),
    its folder writable (created if missing), not a folder itself and not one of ``inputs``
    (inputs are never overwritten)."""
    path = Path(path)
    if formats is not None and path.suffix.lower() not in formats:
        listed = ", ".join(f"{k} ({v})" for k, v in formats.items()) if isinstance(formats, dict) else ", ".join(formats)
        raise OptionError(f"{name} {path}: meccano cannot write {path.suffix.lower() or 'a file without an ending'!r} "
                          f"here; use one of {listed}")
    if path.is_dir():
        raise OptionError(f"{name} {path}: is a folder, not a file")
    for i in inputs:
        if i is not None and Path(i).exists() and path.exists() and os.path.samefile(path, i):
            raise OptionError(f"{name} {path}: is the input file; meccano never overwrites its input")
    output_folder(name, path.parent if str(path.parent) else ".")
    if path.exists() and not os.access(path, os.W_OK):
        raise OptionError(f"{name} {path}: exists and is not writable")
    return path


def output_prefix(name: str, prefix, suffixes, *, inputs=()) -> Path:
    """A path prefix to which ``suffixes`` are appended (``--png PREFIX``)."""
    raw = str(prefix)
    prefix = Path(prefix)
    if raw.endswith(("/", os.sep)) or prefix.is_dir() or prefix.name in ("", ".", ".."):
        raise OptionError(f"{name} {prefix}: give a file name prefix, not a folder")
    for s in suffixes:
        output_file(name, prefix.parent / (prefix.name + s), inputs=inputs)
    return prefix


def mesh_options(*, eps=None, eps_rel=None, max_error=None, max_error_rel=None, min_level=9, max_level=MAX_LEVEL,
                 max_sweeps=300, polish_sweeps=0, max_elements=None) -> None:
    """The options of :func:`meccano.mesh` (and ``meccano mesh``), checked together."""
    given = [n for n, x in (("eps (--eps)", eps), ("eps_rel (--eps-rel)", eps_rel), ("max_error (--max-error)", max_error),
                            ("max_error_rel (--max-error-rel)", max_error_rel)) if x is not None]
    if len(given) > 1:
        raise OptionError(f"give one tolerance at most, got {' and '.join(given)}")
    positive("the tolerance eps (--eps)", eps)
    positive("the relative tolerance eps_rel (--eps-rel)", eps_rel)
    positive("the distance tolerance max_error (--max-error)", max_error)
    positive("the relative distance tolerance max_error_rel (--max-error-rel)", max_error_rel)
    integer_in("max_level", max_level, 1, MAX_LEVEL)
    integer_in("min_level (--min-level)", min_level, 0, max_level)
    integer_in("max_sweeps", max_sweeps, 0)
    integer_in("polish_sweeps (--polish-sweeps)", polish_sweeps, 0)
    if max_elements is not None:
        integer_in("max_elements (--max-elements)", max_elements, 1)
