"""Damaged input files get one clean line and exit 2 from every command, never a traceback.

Each command reads a valid input once (the control: it works) and then truncated, empty and
bit-flipped copies of it. The flips set the high bit of an ASCII byte of a text file (never
valid UTF-8, so every text reader must refuse it) or of a byte inside a ``.npz`` (caught by the
zip member's CRC-32 or by the zip structure itself), so each damaged copy is a real error.
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from postproc.cli import main as measuretool
from postproc.optimum_cli import main_optimum
from solver.cli import main as sphrun
from templates.study.cli import main_sweep
from templates.study.runners import synthetic_eta
from xmlcase.cli import main as gencase

BIN = Path(sys.executable).parent


def damaged(data: bytes, table: bool = False) -> dict[str, bytes]:
    """Truncated, empty and bit-flipped copies of a file's bytes.

    The last flip is near the end of the content: for a zip (``.npz``) at the end of its
    largest member's data (``pos``, read by every reader and covered by its CRC-32), not in
    the central directory, whose unchecked fields (the archive comment's length, say) a flip
    can change without touching an array. ``table``: a CSV is cut inside a row.
    """
    cut = len(data) // 2
    if table:  # cut inside a row (a cut after a whole value is just a shorter table)
        cut = data.index(b",", cut) + 1
    out = {"empty": b"", "truncated": data[:cut]}
    end = len(data) - 2
    if data[:4] == b"PK\x03\x04":  # the end of the largest member (pos) of the zip
        info = max(zipfile.ZipFile(io.BytesIO(data)).infolist(), key=lambda i: i.file_size)
        off = info.header_offset  # local header: 30 bytes, the name, then its extra field
        extra = int.from_bytes(data[off + 28:off + 30], "little")
        end = off + 30 + len(info.filename) + extra + info.file_size - 10
    for name, at in (("flip-start", 0), ("flip-middle", len(data) // 2), ("flip-end", end)):
        b = bytearray(data)
        b[at] ^= 0x80
        out[name] = bytes(b)
    return out


def expect_clean_error(capsys, status: int, what: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert status == 2, f"{what}: exit {status}, stderr {err!r}"
    assert len(lines) == 1, f"{what}: {len(lines)} lines on stderr: {err!r}"
    assert "Traceback" not in err and ": error: " in lines[0], f"{what}: {err!r}"
    return lines[0]


@pytest.fixture(scope="module")
def built(dambreak_case, tmp_path_factory):
    """dambreak2d at dp = 0.04: its case XML, the gencase output and a 2-snapshot run."""
    xml, case = dambreak_case
    run = tmp_path_factory.mktemp("fuzz") / "run"
    shutil.copytree(case, run)
    subprocess.run([str(BIN / "sphrun"), str(run), "--tmax", "0.002", "--tout", "0.001",
                    "--quiet"], check=True, capture_output=True)
    return {"xml": xml, "case": case, "run": run}


def test_gencase_damaged_case_file(built, tmp_path, capsys):
    src = built["xml"].read_bytes()
    for name, data in damaged(src).items():
        case = tmp_path / f"{name}_Def.xml"
        case.write_bytes(data)
        msg = expect_clean_error(capsys, gencase([str(case), str(tmp_path / name)]), name)
        assert case.name in msg, msg


@pytest.mark.parametrize("which", ["particles", "xml"])
def test_sphrun_damaged_case(built, tmp_path, capsys, which):
    pattern = "*.particles.npz" if which == "particles" else "*.xml"
    for name, data in damaged(next(built["case"].glob(pattern)).read_bytes()).items():
        out = shutil.copytree(built["case"], tmp_path / name)
        target = next(out.glob(pattern))
        target.write_bytes(data)
        msg = expect_clean_error(capsys, sphrun([str(out), "--quiet", "--max-steps", "1"]),
                                 f"{which} {name}")
        assert target.name in msg, msg


@pytest.mark.parametrize("restart", ["1", "last"])
def test_sphrun_restart_damaged_snapshots(built, tmp_path, capsys, restart):
    parts = sorted((built["run"] / "data").glob("Part_*.npz"))
    assert len(parts) == 3
    for name in damaged(parts[1].read_bytes()):
        out = shutil.copytree(built["run"], tmp_path / name)
        hit = parts[1:] if restart == "1" else parts  # 'last' falls back: damage them all
        for p in hit:
            (out / "data" / p.name).write_bytes(damaged(p.read_bytes())[name])
        msg = expect_clean_error(capsys, sphrun([str(out), "--restart", restart, "--quiet",
                                                 "--max-steps", "1"]),
                                 f"--restart {restart} {name}")
        assert "Part_0001.npz" in msg or "no readable snapshot" in msg, msg


def test_measuretool_damaged_snapshot_and_files(built, tmp_path, capsys):
    pts = tmp_path / "points.txt"
    pts.write_text("POINTS\n0.1 0 0.1\n0.2 0 0.1\n")
    spill = tmp_path / "spill.json"
    spill.write_text(json.dumps({"edges": [[0.0, 0.5], [0.5, 0.0]]}) + "\n")
    assert measuretool([str(built["run"]), "-points", str(pts), "-quiet",
                        "-savecsv", str(tmp_path / "ok" / "M")]) == 0
    capsys.readouterr()
    part = sorted((built["run"] / "data").glob("Part_*.npz"))[1]
    for name, data in damaged(part.read_bytes()).items():
        out = shutil.copytree(built["run"], tmp_path / name)
        (out / "data" / part.name).write_bytes(data)
        msg = expect_clean_error(capsys, measuretool([str(out), "-points", str(pts), "-quiet",
                                                      "-savecsv", str(out / "M")]), name)
        assert part.name in msg and "-corrupt:skip" in msg, msg
        # the explicit option leaves it out and measures the others
        assert measuretool([str(out), "-points", str(pts), "-corrupt:skip", "-savecsv",
                            str(out / "M")]) == 0
        res = capsys.readouterr().out
        assert f"left out 1 unreadable snapshot(s) (-corrupt:skip): {part.name}" in res
        assert (out / "M_Vel.csv").read_text().count("\n") == 2 + 4  # header lines + 2 parts
    for src, opt in ((pts, "-points"), (spill, "-spillway")):
        for name, data in damaged(src.read_bytes()).items():
            bad = tmp_path / f"{name}{src.suffix}"
            bad.write_bytes(data)
            msg = expect_clean_error(capsys, measuretool([str(built["run"]), opt, str(bad),
                                                          "-quiet"]), f"{opt} {name}")
            assert bad.name in msg, msg


def _table(path: Path) -> Path:
    rows = ["q,alpha,N,eta"]
    for q in (0.12, 0.24):
        for alpha in (21.8, 45.0):
            for n in (20, 35, 50, 70, 100):
                rows.append(f"{q},{alpha},{n},{synthetic_eta(n, alpha, q):.6f}")
    path.write_text("\n".join(rows) + "\n")
    return path


def test_optimum_damaged_table(tmp_path, capsys):
    table = _table(tmp_path / "results.csv")
    assert main_optimum([str(table), "-o", str(tmp_path / "ok"), "--no-plots", "--quiet"]) == 0
    for name, data in damaged(table.read_bytes(), table=True).items():
        bad = tmp_path / f"{name}.csv"
        bad.write_bytes(data)
        msg = expect_clean_error(capsys, main_optimum([str(bad), "-o", str(tmp_path / name),
                                                       "--no-plots", "--quiet"]), name)
        assert bad.name in msg, msg


@pytest.mark.parametrize("kind", ["spec.json", "spec.toml", "sweep.json"])
def test_sweep_damaged_specification(tmp_path, capsys, kind):
    spec = {"grid": {"N": [30, 60], "alpha": [21.8], "q": [0.1188]}, "runner": "synthetic"}
    if kind == "spec.toml":
        text = ('runner = "synthetic"\n[grid]\nN = [30, 60]\nalpha = [21.8]\n'
                'q = [0.1188]\n')
    else:
        text = json.dumps(spec, indent=2) + "\n"
    src = tmp_path / kind
    src.write_text(text)

    def args(path: Path, root: Path) -> list[str]:
        if kind == "sweep.json":  # resumed from the folder
            root.mkdir(exist_ok=True)
            if path != root / "sweep.json":
                shutil.copy(path, root / "sweep.json")
            return [str(root), "--dry-run"]
        return [str(root), "--spec", str(path), "--dry-run"]

    assert main_sweep(args(src, tmp_path / "ok")) == 0
    assert "2 runs" in capsys.readouterr().out
    for name, data in damaged(src.read_bytes()).items():
        bad = tmp_path / f"{name}-{kind}"
        bad.write_bytes(data)
        msg = expect_clean_error(capsys, main_sweep(args(bad, tmp_path / name)), name)
        assert (kind if kind == "sweep.json" else bad.name) in msg, msg


def test_debug_variable_adds_the_traceback(built, tmp_path, capsys, monkeypatch):
    out = shutil.copytree(built["case"], tmp_path / "dbg")
    next(out.glob("*.particles.npz")).write_bytes(b"")
    monkeypatch.setenv("STEPSPH_DEBUG", "1")
    assert sphrun([str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("sphrun: error: ")


def test_particle_counts_survive(built):
    """The control: the undamaged run that the damaged copies come from is a real one."""
    from solver.snapshot import read_snapshot

    snap = read_snapshot(sorted((built["run"] / "data").glob("Part_*.npz"))[-1])
    assert snap.n > 1000 and np.isfinite(snap.pos).all()
