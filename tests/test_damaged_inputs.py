"""Damaged logs and sweep folders, and output paths onto inputs: each is
refused with a message (exit 1) that names the file and where it is damaged,
never an internal error (exit 4), never a silently empty or different
result, and no command writes over what it reads. Found by fuzzing the CLI
(a helper's ~650 commands: corrupt MCAP logs, damaged sweep folders, --rrd
and --out onto inputs)."""
from __future__ import annotations

import hashlib
import json
import random
import struct
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.logs import read_log

ROOT = Path(__file__).resolve().parents[1]
TOY = Path(__file__).resolve().parent / "sweep_toy.py"
CHUNK = 0x06        # the MCAP opcode of a chunk record


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("run") / "run"
    assert main(["run", str(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml"), "--out",
                 str(out), "--quiet", "--set", "outputs.figures=false",
                 "--set", "duration_s=3"]) == 0
    return out / "run.mcap"


def chunks(data: bytes) -> list[tuple[int, int]]:
    """(start, length) of every chunk record's body, walking the records
    from the magic on: opcode (1 byte), length (8, little-endian), body."""
    out, at = [], 8
    while at + 9 <= len(data):
        opcode, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        if opcode == CHUNK:
            out.append((at + 9, length))
        at += 9 + length
    return out


def test_a_log_cut_at_its_end_replays_and_recovers_every_whole_chunk(log, tmp_path, capsys):
    """Cut inside its summary (a writer killed while closing): was exit 4
    (struct.error); now read up to the data's end: every message there."""
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(log.read_bytes()[:-100])
    assert main(["replay", str(cut), "--rrd", str(tmp_path / "cut.rrd")]) == 0
    assert "truncated" in capsys.readouterr().err
    assert main(["recover", str(cut), "--out", str(tmp_path / "fixed.mcap")]) == 0
    whole = sum(1 for _ in read_log(log))
    assert f"{whole} messages" in capsys.readouterr().out
    assert sum(1 for _ in read_log(tmp_path / "fixed.mcap")) == whole > 100


def test_a_flipped_byte_in_a_chunk_is_damage_not_a_truncated_tail(log, tmp_path, capsys):
    """A flipped byte in a chunk's compressed records (its CRC or zstd's own
    check fails) was exit 4 or, past a UnicodeDecodeError, read as a torn
    tail: the log silently ended there. Every chunk, flipped in its middle,
    is refused naming the byte; replay, recover and read_log alike."""
    data = log.read_bytes()
    found = chunks(data)
    assert len(found) >= 3, found          # the fixture's log has several chunks
    for k, (start, length) in enumerate(found):
        bad = bytearray(data)
        bad[start + length // 2] ^= 0xFF
        path = tmp_path / f"flip{k}.mcap"
        path.write_bytes(bytes(bad))
        for argv in (["replay", str(path), "--rrd", str(tmp_path / f"flip{k}.rrd")],
                     ["recover", str(path), "--out", str(tmp_path / f"rec{k}.mcap")]):
            assert main(argv) == 1, (k, argv)
            err = capsys.readouterr().err
            assert f"{path}: damaged at or before byte" in err and "internal error" not in err


def test_no_flipped_or_zeroed_byte_is_an_internal_error(log, tmp_path, capsys):
    """40 seeded damages anywhere in the file (one flipped byte, or 64 zeroed
    bytes): each replays (what no check covers, an attachment's text) or is
    refused with a message; none is exit 4, and every refusal names the file."""
    data = log.read_bytes()
    rng = random.Random(2026)
    codes = []
    for k in range(40):
        bad = bytearray(data)
        at = rng.randrange(8, len(data) - 8)
        if k % 2:
            bad[at:at + 64] = bytes(64)
        else:
            bad[at] ^= 0xFF
        path = tmp_path / f"d{k}.mcap"
        path.write_bytes(bytes(bad))
        codes.append(main(["replay", str(path), "--rrd", str(tmp_path / f"d{k}.rrd")]))
        err = capsys.readouterr().err
        assert codes[-1] in (0, 1) and "internal error" not in err, (k, at, err)
        if codes[-1] == 1:
            assert err.startswith(str(path)), err
    assert codes.count(1) >= 20, codes      # most of a log is its checked chunks


def test_no_output_is_written_over_an_input(log, tmp_path, capsys):
    """replay --rrd onto its log, recover --out onto its log or onto another
    log: each overwrote the file (exit 0); now refused, the files unchanged."""
    before = digest(log)
    assert main(["replay", str(log), "--rrd", str(log)]) == 1
    assert "takes a .rrd file" in capsys.readouterr().err
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(log.read_bytes()[:-100])
    other = tmp_path / "other.mcap"
    other.write_bytes(log.read_bytes())
    assert main(["recover", str(torn), "--out", str(torn)]) == 1
    assert "which this command reads" in capsys.readouterr().err
    assert main(["recover", str(torn), "--out", str(other)]) == 1
    assert "exists" in capsys.readouterr().err
    for folder in (tmp_path / "nowhere" / "x.rrd", tmp_path, Path("/proc/x.rrd")):
        assert main(["replay", str(log), "--rrd", str(folder)]) == 1
        assert "internal error" not in capsys.readouterr().err
    assert digest(log) == before and digest(other) == digest(log)
    # its own earlier copy (the default path) is replaced: recover twice is fine
    assert main(["recover", str(torn)]) == 0 and main(["recover", str(torn)]) == 0


def test_a_damaged_wall_clock_side_file_is_refused_at_its_line(log, tmp_path, capsys):
    copy = tmp_path / "run.mcap"
    copy.write_bytes(log.read_bytes())
    side = tmp_path / "run.wallclock.jsonl"
    side.write_text('{"a": 1}\n[1, 2]\n')
    assert main(["replay", str(copy), "--rrd", str(tmp_path / "a.rrd")]) == 1
    assert f"{side}:1: not a wall-clock row" in capsys.readouterr().err
    side.write_text('{"topic": "/x", "t_ns": 1, "s": 0.1}\n{bad\n{"topic": "/x", "t_ns": 2}\n')
    assert main(["replay", str(copy), "--rrd", str(tmp_path / "b.rrd")]) == 1
    assert f"{side}:2: not a JSON line" in capsys.readouterr().err
    side.write_text('{"topic": "/x", "t_ns": 1, "s": 0.1}\n{"topic": "/x", "t_')  # torn
    assert main(["replay", str(copy), "--rrd", str(tmp_path / "c.rrd")]) == 0


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("sweep")
    (folder / "toy.yaml").write_text(
        "name: toy\nseed: 0\nduration_s: 2\nnetworks:\n  net: {model: gaussian, mean_s: 0.02, "
        "std_s: 0.005}\nsetup:\n  kind: toy_loop\n  sensor_network: net\n")
    file = folder / "sweep.yaml"
    file.write_text(f"name: toy sweep\nbase: toy.yaml\nimports: [{TOY}]\nseed: 1\n"
                    "replicates: 3\nmetrics: [iae]\n")
    out = folder / "out"
    assert main(["sweep", str(file), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    return file, out


def _copy(out: Path, to: Path) -> Path:
    import shutil
    return Path(shutil.copytree(out, to))


def test_damaged_sweep_folders_are_refused_naming_the_file(sweep_dir, tmp_path, capsys):
    """Each was exit 4 (ArrowInvalid, ParserError, JSONDecodeError, TypeError)
    or, a journal line with a status of 5, counted 0 ok by report and 2 ok
    by resume; now exit 1, naming the file (and the journal's line)."""
    file, out = sweep_dir
    # summary.parquet: not a Parquet table
    d = _copy(out, tmp_path / "a")
    (d / "summary.parquet").write_text("hello\n")
    assert main(["report", str(d), "--no-plots"]) == 1
    assert f"{d / 'summary.parquet'}: damaged" in capsys.readouterr().err
    # sweep.yaml: not YAML
    d = _copy(out, tmp_path / "b")
    (d / "sweep.yaml").write_text("metrics: [max(\n")
    assert main(["report", str(d), "--no-plots"]) == 1
    assert f"{d / 'sweep.yaml'}: damaged (not YAML" in capsys.readouterr().err
    # manifest.json: not a sweep's object
    for text in ("{bad", "[1]"):
        d = _copy(out, tmp_path / f"c{len(text)}")
        (d / "manifest.json").write_text(text)
        assert main(["sweep", str(file), "--out", str(d), "--resume", "--workers", "0",
                     "--quiet"]) == 1
        assert f"{d / 'manifest.json'}: damaged" in capsys.readouterr().err
    # journal.jsonl: a whole line that is not a run's entry, in report and resume alike
    d = _copy(out, tmp_path / "e")
    lines = (d / "journal.jsonl").read_text().splitlines()
    assert len(lines) == 3
    lines[1] = json.dumps({**json.loads(lines[1]), "status": 5})
    (d / "journal.jsonl").write_text("\n".join(lines) + "\n")
    (d / "summary.parquet").unlink()
    for argv in (["report", str(d), "--no-plots"],
                 ["sweep", str(file), "--out", str(d), "--resume", "--workers", "0", "--quiet"]):
        assert main(argv) == 1
        assert f"{d / 'journal.jsonl'}:2: damaged" in capsys.readouterr().err


def test_the_sweep_view_never_writes_over_the_sweeps_records(sweep_dir, tmp_path, capsys):
    _, out = sweep_dir
    d = _copy(out, tmp_path / "v")
    before = {p.name: digest(p) for p in d.iterdir() if p.is_file()}
    for name in ("journal.jsonl", "summary.parquet", "manifest.json"):
        assert main(["report", str(d), "--no-plots", "--rrd", str(d / name)]) == 1
        assert "takes a .rrd file" in capsys.readouterr().err
    assert {p.name: digest(p) for p in d.iterdir() if p.is_file()} == before


@pytest.mark.parametrize("argv, words", [
    (["example", "servo-can", "--no-interference", "--mode", "interference"],
     "--no-interference is --mode quiet"),
    (["example", "servo", "--seed", "-1"], "must be >= 0, got -1"),
    (["run", "experiments/thesis/6_1_nominal_dpc.yaml", "--seed", "-1", "--out", "{tmp}/r"],
     "must be >= 0, got -1"),
    (["sweep", "{sweep}", "--out", "{tmp}/s", "--retry-failed"], "use it with --resume"),
    (["report", "{out}", "--rrd", "--runs", ","], "names no run"),
    # the --seed won over the --set, silently
    (["run", "experiments/thesis/6_1_nominal_dpc.yaml", "--seed", "3", "--set", "seed=7",
      "--out", "{tmp}/r"], "both set the seed"),
])
def test_contradictory_or_empty_options_are_usage_errors(argv, words, sweep_dir, tmp_path,
                                                         capsys, monkeypatch):
    """Each ran as if the option were not there (exit 0), or exit 1 for a
    command-line value; now exit 2, as every other wrong option, before
    anything runs (the outputs, were it to run, go to a scratch folder)."""
    monkeypatch.chdir(ROOT)
    file, out = sweep_dir
    argv = [a.format(tmp=tmp_path, sweep=file, out=out) for a in argv]
    assert main(argv) == 2
    assert words in capsys.readouterr().err
    assert not (tmp_path / "r").exists() and not (tmp_path / "s").exists()


# -- a run's inputs and outputs, --set (a helper's ~260 YAML-structure, path and --set inputs) --
SHORT = ["--set", "outputs.figures=false", "--set", "duration_s=1", "--quiet"]


def _experiment(folder: Path, name: str = "e.yaml", csv: str | None = None) -> Path:
    text = (ROOT / "experiments/thesis/6_2_dpc_with_delay.yaml").read_text()
    if csv is not None:     # the UWB delay read from a CSV next to the file
        text = text.replace("{model: gaussian, mean_s: 0.2062, std_s: 0.0414}",
                            f"{{model: empirical, file: {csv}, column: delay_ms, "
                            "scale_s: 0.001}")
    path = folder / name
    path.write_text(text)
    return path


def test_force_and_live_rrd_never_delete_or_write_over_an_input(tmp_path, capsys):
    """--force on the folder of a network's CSV deleted it; --force on a
    folder holding a link to the experiment deleted the link; --live-rrd onto
    the experiment or the run's own log wrote the stream over it; --live-rrd
    into a folder or a missing one was exit 4 with a partial log. All exit 1
    now, before anything is written, every input unchanged."""
    data = tmp_path / "data"
    data.mkdir()
    (data / "t.csv").write_text("test,delay_ms\n1,200\n2,210\n")
    exp = _experiment(tmp_path, csv="data/t.csv")
    assert main(["run", str(exp), "--out", str(data), "--force", *SHORT]) == 1
    assert "--force would delete" in capsys.readouterr().err and (data / "t.csv").exists()
    links = tmp_path / "links"
    links.mkdir()
    (links / "link.yaml").symlink_to(exp)
    assert main(["run", str(links / "link.yaml"), "--out", str(links), "--force", *SHORT]) == 1
    assert (links / "link.yaml").is_symlink()
    before = digest(exp)
    out = tmp_path / "out"
    for rrd, words in ((exp, "takes a .rrd file"), (out / "run.mcap", "takes a .rrd file"),
                       (tmp_path, "takes a .rrd file"), (tmp_path / "no" / "x.rrd",
                                                         "does not exist")):
        assert main(["run", str(exp), "--out", str(out), "--live", "--live-rrd", str(rrd),
                     *SHORT]) == 1
        assert words in capsys.readouterr().err
        assert not out.exists()
    assert digest(exp) == before
    # a .rrd inside the new --out is fine: the folder is made first
    assert main(["run", str(exp), "--out", str(out), "--live-rrd", str(out / "live.rrd"),
                 *SHORT]) == 0
    assert (out / "live.rrd").stat().st_size > 0 and (out / "run.mcap").exists()


def test_files_that_are_no_text_are_refused_before_they_are_read(tmp_path, capsys):
    """/dev/zero was read until the memory ran out, a pipe blocked for ever,
    a name with a lone surrogate (\\ud800) crashed the printing (exit 4)."""
    import os

    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    for path in ("/dev/zero", str(fifo)):
        assert main(["validate", path]) == 1
        assert "not a regular file (a device or a pipe)" in capsys.readouterr().err
    bad = tmp_path / "s.yaml"
    bad.write_text('name: "\\ud800"\nduration_s: 1\nsetup: {kind: dpc_carts}\n')
    assert main(["validate", str(bad)]) == 1
    assert f"{bad}:1:7: name: not Unicode text: a lone surrogate" in capsys.readouterr().err


@pytest.mark.parametrize("value, words", [
    ("0240", "octal"), ("on", "YAML 1.1"), ("!!binary aGVsbG8=", "!!binary"),
    ("{a: 1, a: 2}", "duplicate key"), ("{<<: {a: 1}}", "merge keys"),
    ("[" * 2000 + "]" * 2000, "nested too deeply"),
])
def test_a_set_value_is_read_by_a_files_rules(value, words, tmp_path, capsys):
    """--set x0_deviation.4=0240 ran 160 mm, seed=010 seed 8, =on true, a
    merge key merged; a deeply nested value was a RecursionError traceback.
    Each is now a usage error (exit 2) with the file loader's message."""
    exp = _experiment(tmp_path)
    assert main(["run", str(exp), "--out", str(tmp_path / "o"), "--set",
                 f"setup.x0_deviation.4={value}"]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


def test_a_path_given_again_takes_its_last_value_and_numbers_reach_keys(tmp_path, capsys):
    """x0_deviation.4=100, x0_deviation=[...240...], x0_deviation.4=50 ran
    240 (the repeated key kept its first place); a network named "1" could
    not be reached (the 1 became an index)."""
    from netsim.experiments import parse_overrides, validate

    exp = _experiment(tmp_path)
    whole = "[0, 0, 0, 0, 240, 0, -240, 0]"
    overrides = parse_overrides(["setup.x0_deviation.4=100", f"setup.x0_deviation={whole}",
                                 "setup.x0_deviation.4=50"])
    _, _, params = validate(exp, overrides)
    assert params.x0_deviation[4] == 50
    named = tmp_path / "n.yaml"
    named.write_text(exp.read_text().replace("  uwb:", "  \"1\":").replace(
        "sensor_network: uwb", "sensor_network: \"1\""))
    exp_, _, _ = validate(named, parse_overrides(["networks.1.mean_s=0.1"]))
    assert exp_.networks["1"]["mean_s"] == 0.1


def test_a_set_value_its_field_refuses_is_located_on_the_command_line(tmp_path, capsys):
    """run and design put `--set setup.design.alpha=0` at the file's setup:
    line (where no alpha is) with exit 1, sweep at the command line with
    exit 2; all three now say the command line, exit 2. The file's own
    problems stay at their lines, exit 1."""
    exp = _experiment(tmp_path)
    for argv in (["design", str(exp)], ["run", str(exp), "--out", str(tmp_path / "o")]):
        assert main([*argv, "--set", "setup.design.alpha=0"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("(command line):0:0: --set setup.design.alpha: Input should be "
                              "greater than 0"), err
        assert str(exp) not in err
    bad = tmp_path / "bad.yaml"
    bad.write_text(exp.read_text().replace("controller: dpc", "controller: dpc\n  horizon: 7"))
    line = bad.read_text().splitlines().index("  horizon: 7") + 1
    assert main(["design", str(bad), "--set", "setup.design.alpha=0.5"]) == 1
    assert f"{bad}:{line}:3: setup.horizon: controller 'dpc' does not read it" in \
        capsys.readouterr().err
