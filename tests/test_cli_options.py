"""Every command checks its options before any work: a bad option is a typed OptionError
naming it, printed without a traceback, and nothing is written."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import meccano
from meccano.cli import main
from meccano.options import OptionError

DATA = Path(__file__).resolve().parent.parent / "data" / "surfaces"
SPOT = str(DATA / "spot.obj")


def test_version():
    out = subprocess.run([sys.executable, "-m", "meccano", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"meccano {meccano.__version__}"


def _fails(capsys, argv, *needles):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for n in needles:
        assert n in err, err
    return err


def test_mesh_output_format_is_checked_before_meshing(tmp_path, capsys, monkeypatch):
    # meshing would be an error here: the option must be refused before it
    monkeypatch.setattr("meccano.cli.mesh.mesh", lambda *a, **k: pytest.fail("meshed before checking -o"))
    err = _fails(capsys, ["mesh", SPOT, "-o", str(tmp_path / "out.xyz")], "-o", ".xyz", ".vtu", ".msh", ".mesh")
    assert "meccano mesh: error:" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("extra, needle", [
    (["--eps-rel", "-1"], "--eps-rel"),
    (["--eps", "nan"], "--eps"),
    (["--max-error", "0"], "--max-error"),
    (["--max-error-rel", "-1"], "--max-error-rel"),
    (["--min-level", "-1"], "--min-level"),
    (["--min-level", "31"], "--min-level"),
    (["--max-elements", "0"], "--max-elements"),
    (["--report", "r.txt"], "--report"),
    (["--png", "pics/"], "--png"),
])
def test_mesh_options_are_checked_before_meshing(tmp_path, capsys, monkeypatch, extra, needle):
    monkeypatch.setattr("meccano.cli.mesh.mesh", lambda *a, **k: pytest.fail("meshed before checking options"))
    monkeypatch.chdir(tmp_path)
    _fails(capsys, ["mesh", SPOT, "-o", "out.vtu", *extra], needle)
    assert not (tmp_path / "out.vtu").exists()


def test_an_output_folder_that_cannot_be_made_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("meccano.cli.mesh.mesh", lambda *a, **k: pytest.fail("meshed before checking --report"))
    (tmp_path / "afile").write_text("x")
    _fails(capsys, ["mesh", SPOT, "-o", str(tmp_path / "out.vtu"), "--report", str(tmp_path / "afile" / "r.json")],
           "--report", "cannot create the folder")


def test_inputs_are_never_overwritten(tmp_path, capsys):
    src = tmp_path / "s.vtu"
    src.write_bytes(b"not a mesh")
    _fails(capsys, ["smooth", str(src), "-o", str(src)], "never overwrites its input")
    assert src.read_bytes() == b"not a mesh"


@pytest.mark.parametrize("argv, needle", [
    (["check", SPOT, "-o", "x.xyz"], "-o"),
    (["check", SPOT, "--merge-tolerance", "-1"], "--merge-tolerance"),
    (["check", "missing.obj"], "no such file"),
    (["check", __file__], "unknown format"),
    (["param", SPOT, "--edge", "0"], "--edge"),
    (["param", SPOT, "--center", "0", "inf", "0"], "--center"),
    (["param", SPOT, "--png", "map.jpg"], "--png"),
    (["smooth", "missing.vtu", "-o", "y.vtu"], "no such file"),
    (["quality", "missing.vtu"], "no such file"),
    (["compare", SPOT, "--out", "d", "--timeout", "0"], "--timeout"),
    (["compare", SPOT, "--out", "d", "--eps-rel", "-2"], "--eps-rel"),
])
def test_other_commands_check_their_options(tmp_path, capsys, monkeypatch, argv, needle):
    monkeypatch.chdir(tmp_path)
    _fails(capsys, argv, needle)


def test_smooth_options(tmp_path, capsys):
    src = tmp_path / "m.vtu"
    src.write_text("x")
    for extra, needle in ((["--sweeps", "-1"], "--sweeps"), (["--power", "0.5"], "--power"),
                          (["--epsilon", "0"], "--epsilon"), (["--tolerance", "-1"], "--tolerance")):
        _fails(capsys, ["smooth", str(src), "-o", str(tmp_path / "o.vtu"), *extra], needle)


def test_the_python_api_raises_option_error():
    import numpy as np
    with pytest.raises(OptionError, match="min-level"):
        meccano.mesh(np.zeros((4, 3)), np.zeros((4, 3), int), min_level=99)
    with pytest.raises(OptionError, match="one tolerance at most"):
        meccano.mesh(np.zeros((4, 3)), np.zeros((4, 3), int), eps=1.0, eps_rel=1.0)
    assert issubclass(OptionError, meccano.MeccanoError)


def test_the_default_tolerance_the_help_names_is_the_one_the_core_meshes_at(capsys):
    from meccano import _core
    with pytest.raises(SystemExit) as stop:
        main(["mesh", "--help"])
    assert stop.value.code == 0
    assert f"(default {_core.DEFAULT_EPS_REL:g})" in capsys.readouterr().out
    s = meccano.read_surface(SPOT)
    tets = lambda **tol: meccano.mesh(s.vertices, s.faces, **tol).report["tets"]  # noqa: E731
    default = tets()
    assert tets(eps_rel=_core.DEFAULT_EPS_REL) == default
    assert tets(eps_rel=8 * _core.DEFAULT_EPS_REL) != default  # the tolerance tells meshes apart
