"""No input overwritten, no half-written output (shipid_common.files and every command).

- Every command with an output refuses an output that is one of its inputs, however it is spelt
  (the same name, ``./name``, an absolute path, a symlink, a hard link): exit 2, one stderr line
  with "same as" and the file's name, the input's bytes unchanged.
- An output that is a folder, or in a folder that does not exist, is refused before the work
  (identify returns at once instead of after its fit).
- ``atomic_write`` leaves the old file whole when the write fails (read-only folder, full disk,
  an error of the writer) or the writer is killed by SIGKILL, and leaves no temporary file
  behind except the killed writer's own.
"""
from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from shipid_common import files
from fmu_builder.cli import main as fmu_builder_main
from shipid.cli import main as shipid_main
from shipid.tank import run_maneuver

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fmu_models import rvr_like_model  # noqa: E402

OLD = b"# the user's file: must survive\n1,2,3\n"


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """A folder with two small tank records, a table, a model JSON and a stand-in FMU."""
    d = tmp_path_factory.mktemp("safety")
    run_maneuver("kcs", "zigzag -10 -10", 30.0, noise=True, seed=1).to_csv(d / "zz10.csv")
    run_maneuver("kcs", "zigzag -20 -20", 30.0, noise=True, seed=2).to_csv(d / "zz20.csv")
    (d / "table.csv").write_text("t[s],u[m/s],v[m/s],r[deg/s],psi[deg],delta[deg]\n"
                                 "0,1,0,0,0,0\n0.1,1,0,0,0,0\n", encoding="utf-8")
    rvr_like_model(d / "model.json")
    (d / "ship.fmu").write_bytes(b"PK not really an FMU: never opened when -o is refused")
    from fmu_builder.cli import build_parser as fmu_builder_parser
    from shipid.cli import build_parser

    build_parser(), fmu_builder_parser()  # import every subcommand now: the timings are the commands'
    return d


@pytest.fixture
def here(work, monkeypatch):
    """Run in the work folder, so that relative spellings of the inputs mean what they say."""
    monkeypatch.chdir(work)
    return work


#: (program, argv with {out} for the output, the input the output collides with)
COMMANDS = [
    ("shipid", ["identify", "zz10.csv", "zz20.csv", "-o", "{out}"], "zz10.csv"),
    ("shipid", ["identify", "zz10.csv", "zz20.csv", "-o", "{out}"], "zz20.csv"),
    ("shipid", ["simulate", "model.json", "--rudder-from", "zz10.csv", "-o", "{out}"], "zz10.csv"),
    ("shipid", ["simulate", "model.json", "--maneuver", "zigzag", "20", "20", "-o", "{out}"], "model.json"),
    ("shipid", ["simulate", "model.json", "--maneuver", "zigzag", "20", "20", "--plot", "{out}"], "model.json"),
    ("shipid", ["convert", "table.csv", "--ship", "X", "--lpp", "2", "-o", "{out}"], "table.csv"),
    ("shipid", ["report", "model.json", "zz10.csv", "-o", "{out}"], "zz10.csv"),
    ("shipid", ["report", "model.json", "zz10.csv", "-o", "{out}"], "model.json"),
    ("shipid", ["plot", "zz10.csv", "-o", "{out}"], "zz10.csv"),
    ("shipid", ["fmu-maneuver", "ship.fmu", "--turn", "-35", "-o", "{out}"], "ship.fmu"),
    ("fmu-builder", ["build", "model.json", "-o", "{out}"], "model.json"),
]


def _spellings(name: str, folder: Path) -> dict:
    """The ways of naming the input ``name`` of ``folder`` (the working directory)."""
    link, hard = f"link_to_{name}", f"hard_{name}"
    for p in (link, hard):
        if os.path.lexists(folder / p):
            os.unlink(folder / p)
    os.symlink(name, folder / link)
    os.link(folder / name, folder / hard)
    return {"same": name, "dot": f"./{name}", "absolute": str(folder / name), "symlink": link,
            "hard link": hard}


def _run(program, argv):
    return (shipid_main if program == "shipid" else fmu_builder_main)(argv)


def _one_line(capsys) -> str:
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1, captured.err
    assert "Traceback" not in captured.err
    return captured.err


@pytest.mark.parametrize("spelling", ["same", "dot", "absolute", "symlink", "hard link"])
@pytest.mark.parametrize("program, argv, victim", COMMANDS,
                         ids=[f"{p} {a[0]} {a[a.index('{out}') - 1]} {v}" for p, a, v in COMMANDS])
def test_output_that_is_an_input_is_refused(here, capsys, program, argv, victim, spelling):
    out = _spellings(victim, here)[spelling]
    before, listing = (here / victim).read_bytes(), sorted(here.iterdir())
    start = time.perf_counter()
    assert _run(program, [a.replace("{out}", out) for a in argv]) == 2
    assert time.perf_counter() - start < 1.0  # before any record is read or model fitted
    err = _one_line(capsys)
    assert err.startswith(f"{program} {argv[0]}: error: ")
    assert "input file" in err and "is the same as output file" in err and out in err, err
    if spelling in ("symlink", "hard link"):
        assert victim in err  # the input it is, as the user named it
    assert (here / victim).read_bytes() == before and sorted(here.iterdir()) == listing


def test_the_process_exits_2_with_one_line(here):
    """The issue's own example, as a process: exit status 2, one line on stderr, no traceback."""
    before = (here / "zz10.csv").read_bytes()
    code = "import sys; from shipid.cli import main; sys.exit(main())"
    done = subprocess.run([sys.executable, "-c", code, "identify", "zz10.csv", "zz20.csv", "-o", "zz10.csv"],
                          capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr == ("shipid identify: error: -o zz10.csv: input file is the same as output "
                           "file; expected an output that is not one of the inputs\n")
    assert (here / "zz10.csv").read_bytes() == before


def test_plot_default_output_is_refused_when_it_is_the_input(here, capsys):
    """``shipid plot FILE`` writes FILE's stem + .png here: refused when that is FILE itself."""
    (here / "rec.png").write_bytes((here / "zz10.csv").read_bytes())
    assert shipid_main(["plot", "rec.png"]) == 2
    assert "-o rec.png: input file is the same as output file" in _one_line(capsys)
    assert (here / "rec.png").read_bytes() == (here / "zz10.csv").read_bytes()


def test_outputs_of_one_command_must_differ(here, capsys):
    """simulate's record, its band file and its figure are three files."""
    argv = ["simulate", "model.json", "--maneuver", "zigzag", "20", "20"]
    assert shipid_main(argv + ["-o", "a.csv", "--plot", "./a.csv"]) == 2
    assert "--plot ./a.csv: the same file as -o a.csv; expected a different file for each output" in _one_line(capsys)
    assert shipid_main(argv + ["-o", "a.csv", "--band", "--plot", "a_band.csv"]) == 2
    assert "--plot a_band.csv: the same file as --band a_band.csv" in _one_line(capsys)
    (here / "r_band.csv").write_bytes(OLD)  # the band file of -o r.csv is an input
    assert shipid_main(["simulate", "model.json", "--rudder-from", "r_band.csv", "-o", "r.csv", "--band"]) == 2
    assert "--band r_band.csv: input file is the same as output file" in _one_line(capsys)
    assert (here / "r_band.csv").read_bytes() == OLD
    assert not (here / "a.csv").exists() and not (here / "r.csv").exists()


@pytest.mark.parametrize("program, argv", [
    ("shipid", ["identify", "zz10.csv", "-o", "{out}"]),
    ("shipid", ["simulate", "model.json", "--maneuver", "turning", "-35", "-o", "{out}"]),
    ("shipid", ["simulate", "model.json", "--maneuver", "turning", "-35", "--plot", "{out}"]),
    ("shipid", ["convert", "table.csv", "--ship", "X", "--lpp", "2", "-o", "{out}"]),
    ("shipid", ["tank", "--ship", "kcs", "--maneuver", "turning", "-35", "-o", "{out}"]),
    ("shipid", ["report", "model.json", "zz10.csv", "-o", "{out}"]),
    ("shipid", ["plot", "zz10.csv", "-o", "{out}"]),
    ("shipid", ["fmu-maneuver", "ship.fmu", "--turn", "-35", "-o", "{out}"]),
    ("fmu-builder", ["build", "model.json", "-o", "{out}"]),
    ("fmu-builder", ["rudder-csv", "--turn", "-35", "-o", "{out}"]),
], ids=lambda v: v if isinstance(v, str) else " ".join(v[:1]))
@pytest.mark.parametrize("case", ["folder", "missing folder", "file as folder"])
def test_output_folder_problems_are_refused_before_the_work(here, capsys, program, argv, case):
    out, said = {"folder": ("outdir", "-o outdir: is a folder; expected a file to write"),
                 "missing folder": ("no_such/out.x", "-o no_such/out.x: output folder no_such/ does "
                                    "not exist; expected an existing folder"),
                 "file as folder": ("zz20.csv/out.x", "output folder zz20.csv is a file; expected a folder"),
                 }[case]
    (here / "outdir").mkdir(exist_ok=True)
    argv = [a.replace("{out}", out) for a in argv]
    if "--plot" in argv:
        said = said.replace("-o ", "--plot ")
    start = time.perf_counter()
    assert _run(program, argv) == 2
    assert time.perf_counter() - start < 1.0, "refused only after the work"
    assert said in _one_line(capsys)
    assert not (here / "no_such").exists() and list((here / "outdir").iterdir()) == []


@pytest.mark.parametrize("argv, said", [
    (["evaluate", "model.json", "zz10.csv", "--plots", "zz20.csv"],
     "--plots zz20.csv: is a file; expected a folder to write the outputs in"),
    (["evaluate", "model.json", "zz10.csv", "--plots", "zz20.csv/figs"],
     "--plots zz20.csv/figs: zz20.csv is a file; expected a folder"),
    # the figure of the first record would be written over the second record
    (["evaluate", "model.json", "zz10.csv", "figs/00_zz10.png", "--plots", "figs"],
     "--plots figs: it would overwrite the input file figs/00_zz10.png"),
    (["report", "model.json", "zz10.csv", "zz20.csv", "-o", "r.md"],
     "figures folder of -o r_figures: is a file; expected a folder"),
    (["autopilot", "ship.fmu", "--figures", "zz10.csv"],
     "--figures zz10.csv: is a file; expected a folder"),
    (["autopilot", "figs/autopilot_course-change-20.png", "--figures", "figs"],
     "--figures figs: it would overwrite the input file figs/autopilot_course-change-20.png"),
    (["demo", "--out", "zz10.csv"], "--out zz10.csv: is a file; expected a folder"),
    (["demo", "--out", "zz10.csv/demo"], "--out zz10.csv/demo: zz10.csv is a file"),
])
def test_output_folders_are_checked_before_the_work(here, capsys, argv, said):
    (here / "figs").mkdir(exist_ok=True)
    for name in ("00_zz10.png", "autopilot_course-change-20.png"):
        (here / "figs" / name).write_bytes(OLD)
    (here / "r_figures").write_bytes(OLD)  # a file where report's figures folder goes
    start = time.perf_counter()
    assert shipid_main(argv) == 2
    assert time.perf_counter() - start < 1.0
    assert said in _one_line(capsys)
    assert (here / "figs" / "00_zz10.png").read_bytes() == OLD and (here / "r_figures").read_bytes() == OLD
    assert not (here / "r.md").exists()


@pytest.mark.parametrize("argv, said", [
    (["metrics", "."], ".: is a directory"),
    (["simulate", ".", "--maneuver", "turning", "-35"], ".: cannot read a model JSON (Is a directory)"),
])
def test_unreadable_inputs_are_one_line(here, capsys, argv, said):
    assert shipid_main(argv) == 2
    assert said in _one_line(capsys)


def test_os_errors_of_the_work_are_one_line(here, capsys, monkeypatch):
    """An OSError from deep in a command (here a permission error of the record reader) is the
    one line ``<file>: <reason>``, not a traceback; so is fmu-builder's."""
    import shipid.records.io

    def denied(path, *args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(path))

    monkeypatch.setattr(shipid.records.io, "read_record", denied)
    assert shipid_main(["metrics", "zz10.csv"]) == 2
    assert _one_line(capsys) == "shipid metrics: error: zz10.csv: Permission denied\n"
    import fmu_builder.inputs

    monkeypatch.setattr(fmu_builder.inputs, "write_rudder_csv", denied)
    assert fmu_builder_main(["rudder-csv", "--turn", "-35", "-o", "t.csv"]) == 2
    assert _one_line(capsys) == "fmu-builder rudder-csv: error: t.csv: Permission denied\n"


def test_validate_writes_nothing(here, capsys):
    """``fmu-builder validate`` has no output option and writes nothing beside its FMU."""
    before = sorted(p.name for p in here.iterdir())
    assert fmu_builder_main(["validate", "ship.fmu", "--model", "model.json"]) in (1, 2)
    capsys.readouterr()
    assert sorted(p.name for p in here.iterdir()) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in a read-only folder (see the "
                    "simulated read-only folder of test_a_failed_write_keeps_the_old_file)")
def test_read_only_folder_is_refused_before_the_work(tmp_path, capsys):
    out = tmp_path / "ro" / "rec.csv"
    out.parent.mkdir()
    out.write_bytes(OLD)
    os.chmod(out.parent, 0o555)
    try:
        assert shipid_main(["tank", "--ship", "kcs", "--maneuver", "turning", "-35", "-o", str(out)]) == 2
        assert f"output folder {out.parent}{os.sep} is not writable" in _one_line(capsys)
        assert out.read_bytes() == OLD
    finally:
        os.chmod(out.parent, 0o755)


# ------------------------------------------------------------------ atomic writes under failure
def _fail_mkstemp(*args, **kwargs):  # the folder became read-only (os.access cannot tell as root)
    raise PermissionError(errno.EACCES, "Permission denied", kwargs.get("dir"))


def _fail_fsync(fd):  # the disk filled while the file was written
    raise OSError(errno.ENOSPC, "No space left on device")


def _fail_replace(src, dst):  # the folder's permissions changed before the rename
    raise PermissionError(errno.EACCES, "Permission denied", src, dst)


FAILURES = {"read-only folder": (_fail_mkstemp, "tempfile.mkstemp", "Permission denied"),
            "full disk": (_fail_fsync, "os.fsync", "No space left on device; the old file is unchanged"),
            "rename refused": (_fail_replace, "os.replace", "Permission denied")}


@pytest.mark.parametrize("failure", FAILURES)
@pytest.mark.parametrize("program, argv, name", [
    ("shipid", ["tank", "--ship", "kcs", "--maneuver", "turning", "-35", "--duration", "5", "-o", "{out}"], "old.csv"),
    ("shipid", ["plot", "zz10.csv", "-o", "{out}"], "old.png"),
    ("shipid", ["simulate", "model.json", "--maneuver", "turning", "-35", "--duration", "5",
                "--rudder-rate", "5", "-o", "{out}"], "old.csv"),
    ("shipid", ["identify", "zz10.csv", "--every", "3", "-o", "{out}"], "old.json"),
    ("shipid", ["convert", "table.csv", "--ship", "X", "--lpp", "2", "-o", "{out}"], "old.csv"),
    ("fmu-builder", ["build", "model.json", "-o", "{out}"], "old.fmu"),
    ("fmu-builder", ["rudder-csv", "--turn", "-35", "-o", "{out}"], "old.csv"),
], ids=lambda v: v if isinstance(v, str) else " ".join(v[:1]))
def test_a_failed_write_keeps_the_old_file(tmp_path, work, capsys, monkeypatch, program, argv, name, failure):
    monkeypatch.chdir(work)
    out = tmp_path / name
    out.write_bytes(OLD)
    fail, where, reason = FAILURES[failure]
    monkeypatch.setattr(where, fail)
    assert _run(program, [a.replace("{out}", str(out)) for a in argv]) == 2
    err = _one_line(capsys)
    assert f"error: {out}: cannot write ({reason})" in err, err
    assert out.read_bytes() == OLD
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]  # no temporary file left


def test_atomic_write_writer_error_keeps_the_old_file(tmp_path):
    target = tmp_path / "model.json"
    target.write_bytes(OLD)
    with pytest.raises(files.OutputError) as err:
        with files.atomic_write(target) as fh:
            fh.write("{ half a mod")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert str(err.value) == f"{target}: cannot write (No space left on device; the old file is unchanged)"
    assert err.value.errno == errno.ENOSPC and err.value.filename == str(target)
    with pytest.raises(KeyError):  # not an OSError: propagates as it is, the temp file removed
        with files.atomic_write(target, "wb") as fh:
            fh.write(b"half")
            raise KeyError("bug")
    assert target.read_bytes() == OLD and [p.name for p in tmp_path.iterdir()] == ["model.json"]


def test_atomic_write_keeps_modes_links_and_devices(tmp_path):
    target = tmp_path / "a.csv"
    target.write_bytes(OLD)
    os.chmod(target, 0o640)
    os.symlink("a.csv", tmp_path / "link.csv")
    with files.atomic_write(tmp_path / "link.csv") as fh:  # through the link: the link stays
        fh.write("new\n")
    assert target.read_text() == "new\n" and os.readlink(tmp_path / "link.csv") == "a.csv"
    assert oct(os.stat(target).st_mode & 0o777) == oct(0o640)
    mask = os.umask(0o027)
    try:
        with files.atomic_write(tmp_path / "fresh.csv") as fh:
            fh.write("x")
    finally:
        os.umask(mask)
    assert oct(os.stat(tmp_path / "fresh.csv").st_mode & 0o777) == oct(0o640)  # 0o666 & ~0o027
    with files.atomic_write(os.devnull) as fh:  # a device is written in place, never replaced
        fh.write("discarded")
    assert Path(os.devnull).is_char_device()


KILLED_WRITER = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {root!r})
    from {module} import atomic_write
    with atomic_write(sys.argv[1]) as fh:
        fh.write("half of the new model")
        fh.flush()
        print("written", flush=True)
        time.sleep(60)
        fh.write(" and the rest")
""")


def test_kill_9_mid_write_leaves_the_old_file(tmp_path):
    """SIGKILL runs no more code: the old file is whole, and the only other file is the killed
    writer's own temporary ``.model.json.<random>.part``; a later write is not confused by it."""
    target = tmp_path / "model.json"
    target.write_bytes(OLD)
    code = KILLED_WRITER.format(root=str(Path(__file__).resolve().parents[1]), module=files.__name__)
    child = subprocess.Popen([sys.executable, "-c", code, str(target)], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline() == "written\n"
        child.send_signal(signal.SIGKILL)
        assert child.wait(timeout=30) == -signal.SIGKILL
    finally:
        child.kill()
        child.stdout.close()
    assert target.read_bytes() == OLD
    stale = [p for p in tmp_path.iterdir() if p != target]
    assert len(stale) == 1 and stale[0].name.startswith(".model.json.") and stale[0].name.endswith(".part")
    assert stale[0].read_text() == "half of the new model"
    with files.atomic_write(target) as fh:
        fh.write("the new model")
    assert target.read_text() == "the new model"
    assert sorted(tmp_path.iterdir()) == sorted([target, stale[0]])  # the stale file untouched


def test_check_output_messages(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.csv").write_bytes(OLD)
    (tmp_path / "d").mkdir()
    assert files.check_output("b.csv", ["a.csv", None]) == Path("b.csv")
    cases = [("a.csv", {}, "-o a.csv: input file is the same as output file; expected an output "
              "that is not one of the inputs", None),
             ("d", {}, "-o d: is a folder; expected a file to write", errno.EISDIR),
             ("x/b.csv", {}, "-o x/b.csv: output folder x/ does not exist; expected an existing "
              "folder (create it first)", errno.ENOENT),
             ("b.csv", {"outputs": {"--plot": "./b.csv"}}, "-o b.csv: the same file as --plot ./b.csv; "
              "expected a different file for each output", None)]
    for path, kwargs, said, code in cases:
        with pytest.raises(OSError) as err:
            files.check_output(path, ["a.csv"], **kwargs)
        assert str(err.value) == said and err.value.errno == code
        assert files.describe_os_error(err.value) == said
    assert files.check_output_folder("new/deeper", ["a.csv"]) == Path("new/deeper")  # created later
    with pytest.raises(OSError, match="it would overwrite the input file a.csv"):
        files.check_output_folder(".", ["a.csv"], names=["a.csv"])
    if os.geteuid() != 0:  # root may write anywhere: os.access says yes
        os.chmod(tmp_path / "d", 0o555)
        with pytest.raises(OSError, match="output folder d/ is not writable"):
            files.check_output("d/b.csv")
    assert files.check_output(os.devnull) == Path(os.devnull)  # written in place: /dev need not be writable
    assert files.describe_os_error(FileNotFoundError(errno.ENOENT, "No such file or directory", "m.json")) \
        == "m.json: No such file or directory"
    assert files.describe_os_error(FileNotFoundError("--tune needs --holdout RECORD")) == "--tune needs --holdout RECORD"


def test_save_png_writes_atomically_and_releases_pyplot_figures(tmp_path, monkeypatch):
    """The one PNG writer of the library: a pyplot figure is closed whether the write succeeds or
    fails (the old file then stays whole); a plain Figure has no pyplot state to release."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from shipid.evaluation.plotting import save_png

    fig = plt.figure()
    assert save_png(fig, tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plt.fignum_exists(fig.number)
    target = tmp_path / "b.png"
    target.write_bytes(OLD)
    fig = plt.figure()
    monkeypatch.setattr(fig, "savefig", lambda *a, **k: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space left on device")))
    with pytest.raises(files.OutputError, match="No space left on device"):
        save_png(fig, target)
    assert target.read_bytes() == OLD and not plt.fignum_exists(fig.number)
    plain = Figure()
    FigureCanvasAgg(plain)
    assert save_png(plain, tmp_path / "c.png").stat().st_size > 0
