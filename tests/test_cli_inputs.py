"""The gaitlab command on bad input: one line on stderr naming the input and what is allowed
(exit status 2), before anything is simulated; Ctrl-C in a sweep says where it stopped and how
to go on (exit status 130); long commands report their phases on stderr and keep stdout for
their results. No test here compiles an MJX rollout: `no_rollouts` makes building one fail."""

import datetime
import functools
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import jax.numpy as jnp
import numpy as np
import pytest
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab import errors
from gaitlab.analysis import replay
from gaitlab.cli import app as cli
from gaitlab.cli import bench as cli_bench
from gaitlab.scenarios import ditch_decisions, push, runner
from gaitlab.sim import limits
from gaitlab.sim.mjx import rollout as mjx_rollout
from gaitlab.sweep import backend_mjx, spec, store

TESTS = pathlib.Path(__file__).resolve().parent
REPO = TESTS.parent


@pytest.fixture(autouse=True)
def no_rollouts(monkeypatch):
    """Building an MJX rollout fails the test: every refusal here must come before one."""

    def refuse(*args, **kwargs):
        raise AssertionError("an MJX rollout was built: the input was not refused before it")

    monkeypatch.setattr(mjx_rollout, "batched_rollout", refuse)
    monkeypatch.setattr(backend_mjx, "simulate", refuse)


def one_line_exit(capsys, argv, code=2, quiet=False) -> str:
    """The one stderr line of `gaitlab ARGV`, which must exit with status code (and, if quiet,
    print nothing on stdout)."""
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == code
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err
    assert not quiet or out == "", out
    return err


# --------------------------------------------------------------------------- the parser


def test_the_parser_imports_no_numerical_library():
    """`gaitlab --help` stays fast: building the parser imports neither numpy nor jax."""
    code = (
        "import sys; from gaitlab.cli import app; app.build_parser(); "
        "heavy = [m for m in ('numpy', 'jax', 'mujoco', 'matplotlib') if m in sys.modules]; "
        "assert not heavy, heavy"
    )
    subprocess.run(
        [sys.executable, "-c", code],
        check=True,
        cwd=REPO,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )


def test_float32_max_is_numpys():
    assert limits.FLOAT32_MAX == float(np.finfo(np.float32).max)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["render", "RUN", "--rollout", "x"], "argument --rollout: invalid int value: 'x'"),
        (["bench", "moon"], "argument what: invalid choice: 'moon'"),
        (["run"], "the following arguments are required: scenario"),
        (["nosuch"], "argument COMMAND: invalid choice: 'nosuch'"),
        (
            ["terrain", "ditch", "--out", "t.png", "--seed", "-5"],
            "argument --seed: expected a seed in [0, 4294967295], got '-5'",
        ),
        (["strategies", "paper-ditch", "100", "--seed", "4294967296"], "argument --seed"),
        (
            ["terrain", "ditch", "--out", "t.png", "--support", "0", "0", "nan"],
            "argument --support: expected a finite number",
        ),
        (["bench", "math", "--vertices", "3"], "argument --vertices: expected an integer >= 4"),
    ],
)
def test_usage_errors_are_one_line(capsys, argv, message):
    err = one_line_exit(capsys, argv)
    assert message in err
    assert "--help" in err


def test_a_value_with_a_leading_minus_is_a_value_and_negative_forces_are_refused(capsys):
    err = one_line_exit(capsys, ["decide", "--forces", "-100,200"])
    assert "gaitlab decide: error: forces_n: need at least one force, each finite, >= 0" in err
    assert "[-100.0, 200.0]" in err
    err = one_line_exit(capsys, ["strategies", "paper-ditch", "-5,100"])
    assert "gaitlab strategies: error: forces: expected comma-separated forces >= 0 N" in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["decide", "--forces=,,"],
            "argument --forces: expected comma-separated numbers (at least one)",
        ),
        (
            ["decide", "--forces", "1e39"],
            "argument --forces: expected comma-separated finite numbers",
        ),
        (
            ["decide", "--forces", "2e5"],
            "forces_n: need at least one force, each finite, >= 0 and <= 100000 N",
        ),
        (["decide", "--time-to-liftoff", "1e39"], "argument --time-to-liftoff: expected a finite"),
        (["decide", "--time-to-liftoff", "3"], "time_to_liftoff_s: must be <= t_max_s (2 s"),
        (["decide", "--gap-width", "11"], "gap_width_m: must be <= 10 m"),
        (
            ["run", "paper-ditch", "--push-force", ","],
            "argument --push-force: expected comma-separated numbers (at least one)",
        ),
        (["run", "paper-ditch", "--push-force", "1e39"], "argument --push-force"),
    ],
)
def test_empty_unrepresentable_and_unphysical_numbers_are_refused(capsys, argv, message):
    assert message in one_line_exit(capsys, argv)


def test_the_ditch_table_refuses_no_forces_and_overflowing_fields():
    with pytest.raises(errors.GaitlabError, match="forces_n: need at least one force"):
        ditch_decisions.decision_table([])
    with pytest.raises(errors.GaitlabError, match="forces_n: .* <= 100000 N"):
        ditch_decisions.decision_table([limits.MAX_PUSH_FORCE_N * 2])
    with pytest.raises(
        errors.GaitlabError, match="mass_kg: must be a positive finite number that fits float32"
    ):
        ditch_decisions.DitchScenario(mass_kg=1e39)


# --------------------------------------------------------------------------- push trials


def test_a_push_trial_must_end_within_the_episode():
    sc = push.get("paper-ditch")
    assert sc.cfg.episode_s == 5.0
    with pytest.raises(
        errors.GaitlabError,
        match=re.escape(
            "push_onset_s: the push (100 s + 0.1 s) ends at 100.1 s, after the 5 s episode of "
            "paper-ditch"
        ),
    ):
        runner.PushTrial(push_onset_s=100.0).resolve(sc)
    with pytest.raises(errors.GaitlabError, match="ends at 5.5 s"):
        runner.PushTrial(push_onset_s=4.0, push_duration_s=1.5).resolve(sc)
    ok = runner.PushTrial(push_onset_s=4.5, push_duration_s=0.5).resolve(sc)  # ends at 5 s
    assert ok.push_onset_s + ok.push_duration_s == sc.cfg.episode_s


def test_a_push_trial_refuses_what_a_sweep_spec_refuses():
    """The bounds of a trial are the spec's (gaitlab.sim.limits): both take the largest force
    and gap, and both refuse anything beyond them."""
    sc = push.get("paper-ditch")
    for field, high in (
        ("push_force_n", limits.MAX_PUSH_FORCE_N),
        ("gap_width_m", limits.MAX_GAP_WIDTH_M),
    ):
        runner.PushTrial(**{field: high}).resolve(sc)
        axes = {**tiny_spec()["axes"], field: [high]}
        spec.from_dict(tiny_spec(sim="lipm", axes=axes))
        beyond = float(np.nextafter(high, np.inf))
        with pytest.raises(errors.GaitlabError, match=f"{field}: must be <= {high:g}"):
            runner.PushTrial(**{field: beyond}).resolve(sc)
        with pytest.raises(
            errors.GaitlabError, match=f"axes.{field}: every value must be <= {high:g}"
        ):
            spec.from_dict(tiny_spec(sim="lipm", axes={**axes, field: [beyond]}))


@pytest.mark.parametrize(
    "fields, message",
    [
        (dict(push_direction_rad=7.0), "push_direction_rad: must be in [-2 pi, 2 pi]"),
        (dict(seed=-1), "seed: must be in [0, 4294967295], got -1"),
        (dict(seed=2**32), "seed: must be in [0, 4294967295]"),
        (dict(push_force_n=float("nan")), "push_force_n: must be a finite number >= 0"),
    ],
)
def test_a_push_trial_names_the_field(fields, message):
    with pytest.raises(errors.GaitlabError, match=re.escape(message)):
        runner.PushTrial(**fields).resolve(push.get("stones-push"))


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["run", "paper-ditch", "--push-onset", "100"],
            "push_onset_s: the push (100 s + 0.1 s) ends at 100.1 s, after the 5 s episode",
        ),
        (["run", "paper-ditch", "--push-force", "2e5"], "push_force_n: must be <= 100000 N"),
        (
            ["run", "paper-ditch", "--push-direction", "1000"],
            "--push-direction: must be in [-360, 360] degrees",
        ),
        (
            ["run", "paper-ditch", "--sim", "c"],
            "--sim: paper-ditch is a push scenario, and the push "
            "scenarios (paper-ditch, stones-push, stones-path) run "
            "on MJX only; allowed: mjx",
        ),
        (["strategies", "paper-ditch", "2e5"], "push_force_n: must be <= 100000 N"),
    ],
)
def test_run_and_strategies_refuse_before_any_rollout(capsys, argv, message):
    assert message in one_line_exit(capsys, argv)


# --------------------------------------------------------------------------- output paths


def test_output_files_in_missing_folders_are_refused_and_nothing_is_made(capsys, tmp_path):
    missing = tmp_path / "missing" / "deeper"
    for argv, option in (
        (["terrain", "ditch", "--out", missing / "t.png"], "--out"),
        (["run", "paper-ditch", "--plot", missing / "p.png"], "--plot"),
        (["run", "stand", "--video", missing / "v.mp4"], "--video"),
        (["render", tmp_path, "--rollout", "0", "--out", missing / "r.mp4"], "--out"),
        (["bench", "math", "--out", missing / "b.json"], "--out"),
    ):
        err = one_line_exit(capsys, [str(a) for a in argv])
        assert f"{option}: the folder {missing} does not exist" in err
    assert not (tmp_path / "missing").exists()


def test_a_plot_or_video_inside_the_results_folder_run_makes_is_taken(tmp_path, capsys):
    """`gaitlab run ... --out DIR --video DIR/v.mp4` (as in results/*/README.md): DIR is made."""
    new = tmp_path / "new"
    for option in ("--video", "--plot"):
        name = new / "sub" / ("v.mp4" if option == "--video" else "p.png")
        with pytest.raises(AssertionError, match="an MJX rollout was built"):  # accepted
            cli.main(["run", "paper-ditch", "--out", str(new), option, str(name)])
        capsys.readouterr()
        err = one_line_exit(
            capsys, ["run", "paper-ditch", "--out", str(tmp_path / "other"), option, str(name)]
        )
        assert re.search(f"{option}: the folder .* or in the results folder", err), err
    assert not new.exists()


def test_output_files_that_are_folders_or_of_another_format_are_refused(capsys, tmp_path):
    for argv, message in (
        (["terrain", "ditch", "--out", tmp_path], f"--out: {tmp_path} is a folder"),
        (
            ["terrain", "ditch", "--out", tmp_path / "t.unknown"],
            "--out: expected a file name ending in .avif, .eps",
        ),
        (["run", "stand", "--plot", tmp_path / "p.txt"], "--plot: expected a file name ending in"),
        (
            ["render", tmp_path, "--rollout", "0", "--out", tmp_path / "r.avi"],
            "--out: expected a file name ending in .mp4",
        ),
        (["bench", "math", "--out", tmp_path], f"--out: {tmp_path} is a folder"),
        (["strategies", "paper-ditch", "100", "--out", tmp_path / "spec.toml"], "--out: "),
    ):
        (tmp_path / "spec.toml").write_text("")
        assert message in one_line_exit(capsys, [str(a) for a in argv])


def test_terrain_names_a_file_that_is_not_toml_and_a_gap_beyond_the_bound(capsys, tmp_path):
    (tmp_path / "notes.txt").write_text("not = toml = at all\n")
    err = one_line_exit(
        capsys, ["terrain", str(tmp_path / "notes.txt"), "--out", str(tmp_path / "t.png")]
    )
    assert f"{tmp_path / 'notes.txt'}: not a TOML file" in err
    err = one_line_exit(
        capsys, ["terrain", "ditch", "--out", str(tmp_path / "t.png"), "--gap-width-m", "11"]
    )
    assert "gap_width_m: must be in [0, 10] m, got 11" in err
    assert not (tmp_path / "t.png").exists()


def test_a_video_without_an_offscreen_renderer_is_refused_before_simulating(
    capsys, tmp_path, monkeypatch
):
    import mujoco

    class NoGL:
        def __init__(self, *args, **kwargs):
            raise RuntimeError("no OpenGL context")

    monkeypatch.setattr(mujoco, "Renderer", NoGL)
    for argv in (
        ["run", "stand", "--video", tmp_path / "v.mp4"],
        ["run", "paper-ditch", "--video", tmp_path / "v.mp4"],
        ["render", tmp_path, "--rollout", "0"],
    ):
        err = one_line_exit(capsys, [str(a) for a in argv])
        assert "video: MuJoCo's offscreen renderer does not start here" in err
        assert "RuntimeError: no OpenGL context" in err


def test_replay_refuses_a_video_name_before_simulating(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / store.SPEC_FILE).write_text(spec.to_toml(spec.from_dict(tiny_spec(sim="mjx"))))
    (run / store.ROLLOUTS_FILE).write_text("rollout_id,outcome\n0,success\n")
    with pytest.raises(ValueError, match="video: expected a .mp4 file name, got"):
        replay.replay(run, 0, run / "x.avi")
    (run / store.ROLLOUTS_FILE).write_text("rollout_id,outcome\n0,success\n,succ")
    with pytest.raises(ValueError, match="rollouts.csv: row 2 has no integer rollout_id"):
        replay.replay(run, 5)


@pytest.mark.slow
def test_bench_writes_a_new_file_in_the_current_folder_and_keeps_the_old(
    tmp_path, monkeypatch, capsys
):
    """Run from the repository root, `gaitlab bench` used to replace results/bench/*.json."""
    committed = tmp_path / "results" / "bench" / "math-cpu.json"
    committed.parent.mkdir(parents=True)
    committed.write_text('{"committed": true}')
    monkeypatch.chdir(tmp_path)
    cli.main(["bench", "math", "--batch", "4", "--repeats", "1", "--regions", "2"])
    assert committed.read_text() == '{"committed": true}'
    [written] = tmp_path.glob("bench-math-cpu-*.json")
    assert f"wrote {written.name}" in capsys.readouterr().out
    assert json.loads(written.read_text())["benchmark"] == "math"


def test_the_default_bench_file_is_never_one_that_exists(tmp_path):
    now = datetime.datetime(2026, 12, 23, 14, 5, 9)
    first = cli_bench.default_out("step", "NVIDIA H100 80GB HBM3", now, tmp_path)
    assert first == tmp_path / "bench-step-nvidia-h100-80gb-hbm3-20261223-140509.json"
    first.write_text("{}")
    second = cli_bench.default_out("step", "NVIDIA H100 80GB HBM3", now, tmp_path)
    assert second.name == "bench-step-nvidia-h100-80gb-hbm3-20261223-140509-2.json"
    second.with_suffix(".png").write_bytes(b"")  # its figure alone blocks the name too
    assert cli_bench.default_out("step", "NVIDIA H100 80GB HBM3", now, tmp_path).name == (
        "bench-step-nvidia-h100-80gb-hbm3-20261223-140509-3.json"
    )


# --------------------------------------------------------------------------- plot, end to end


@pytest.fixture
def lipm_folder(tmp_path) -> pathlib.Path:
    """A folder holding a sweep's spec and nothing else (no chunks, no tables)."""
    run = tmp_path / "run"
    run.mkdir()
    (run / store.SPEC_FILE).write_text(spec.to_toml(spec.from_dict(tiny_spec(sim="lipm"))))
    return run


def test_plot_without_tables_a_cut_table_or_a_file_is_one_line(lipm_folder, tmp_path, capsys):
    cases = [(lipm_folder, f"{lipm_folder / store.ROLLOUTS_FILE}: no such file")]
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / store.SPEC_FILE).write_text((lipm_folder / store.SPEC_FILE).read_text())
    (cut / store.GRID_FILE).write_text("strategy,n\nnone,4\nfu")
    (cut / store.ROLLOUTS_FILE).write_text("rollout_id,outcome\n0,success\n1,succ")
    cases.append((cut, f"{cut / store.ROLLOUTS_FILE}: cut short (its last row has no line end)"))
    cases.append((cut / store.SPEC_FILE, f"{cut / store.SPEC_FILE}: a file, not a results folder"))
    for run, message in cases:
        err = one_line_exit(capsys, ["plot", str(run)], quiet=True)
        assert err.startswith("gaitlab plot: error: ") and message in err, err
    err = one_line_exit(capsys, ["plot", str(cut), "--compare", str(cut)])
    assert f"{cut / store.GRID_FILE}: cut short" in err


# --------------------------------------------------------------------------- Ctrl-C, OSError


# A `gaitlab sweep` of the toy backend in a process of its own, each batch TOY_CALL_DELAY_S long.
# The child handles Ctrl-C as one started from a shell does, whatever SIGINT disposition or mask
# the test worker process has come to hand down (both are inherited across exec).
RUNNER = """
import signal, sys
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
signal.signal(signal.SIGINT, signal.default_int_handler)
from gaitlab.cli import app
from gaitlab.sweep import backends
backends.BACKENDS["toy"] = "toy_backend"
app.main(sys.argv[1:])
"""


@pytest.mark.slow
@pytest.mark.usefixtures("toy_registered")
def test_ctrl_c_in_a_sweep_says_where_it_stopped_and_the_same_command_resumes(tmp_path):
    spec_path, out = tmp_path / "tiny.toml", tmp_path / "run"
    # Nine batches of 2 s: the interrupt lands with most of them left even when a loaded host
    # delays the poll below or the chunk's write by seconds.
    spec_path.write_text(spec.to_toml(spec.from_dict(tiny_spec(batch_size=8))))
    env = {
        **os.environ,
        "JAX_PLATFORMS": "cpu",
        "TOY_CALL_DELAY_S": "2",
        "PYTHONPATH": os.pathsep.join([str(TESTS), str(REPO), os.environ.get("PYTHONPATH", "")]),
    }
    argv = [
        sys.executable,
        "-c",
        RUNNER,
        "sweep",
        str(spec_path),
        "--out",
        str(out),
        "--no-plots",
        "--quiet",
    ]
    sweep = subprocess.Popen(
        argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 240
    while not list((out / store.CHUNKS_DIR).glob("*.npz")) and time.monotonic() < deadline:
        assert sweep.poll() is None, sweep.communicate()
        time.sleep(0.1)
    sweep.send_signal(signal.SIGINT)
    stdout, stderr = sweep.communicate(timeout=120)
    assert sweep.returncode == cli.EXIT_INTERRUPTED, (
        stderr,
        signal.getsignal(signal.SIGINT),
        signal.pthread_sigmask(signal.SIG_BLOCK, set()),
    )
    assert "Traceback" not in stderr and stdout == ""
    done = sum(b - a for a, b in store.finished_ranges(out))
    assert 0 < done < 72
    assert stderr.splitlines() == [
        f"gaitlab sweep: interrupted: {done}/72 rollouts done in {out}; run the same command "
        f"again to resume where it stopped: gaitlab sweep {spec_path} --out {out}"
    ]
    env["TOY_CALL_DELAY_S"] = "0"
    finished = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=240)
    assert finished.returncode == 0, finished.stderr
    assert f"72 rollouts of tiny (toy), {72 - done} run now, {done} resumed" in (finished.stdout)


@pytest.mark.parametrize(
    "error, code, line",
    [
        (
            PermissionError(13, "Permission denied", "/x/y.csv"),
            1,
            "gaitlab info: error: /x/y.csv: Permission denied",
        ),
        (KeyboardInterrupt(), 130, "gaitlab info: interrupted"),
        (errors.GaitlabError("a: first\nsecond"), 2, "gaitlab info: error: a: first; second"),
    ],
)
def test_other_failures_are_one_line(capsys, monkeypatch, error, code, line):
    def fails(args):
        raise error

    monkeypatch.setattr(cli, "_command", lambda *names: fails)
    assert one_line_exit(capsys, ["info"], code=code) == line + "\n"


# --------------------------------------------------------------------------- progress


@pytest.mark.slow
def test_decide_reports_its_phases_on_stderr_and_keeps_stdout(capsys):
    cli.main(["decide", "--forces", "0,700", "--strategies", "none,full"])
    out, err = capsys.readouterr()
    rows = ditch_decisions.decision_table([0.0, 700.0], strategies=["none", "full"])
    assert out == ditch_decisions.format_table(rows, ditch_decisions.DitchScenario()) + "\n"
    phase, done = err.splitlines()
    assert re.fullmatch(
        r"\[ *\d+\.\d s\] compiling and deciding 2 forces x 2 strategies\.\.\.", phase
    ), err
    assert re.fullmatch(r"done in \d+\.\d s", done), err


def test_run_cases_reports_each_phase_after_validating(monkeypatch):
    batches = []

    def fake_rollout(cfg, layouts, params, record_every):
        def run(inputs):
            batches.append(len(inputs.push_force_n))
            return {"outcome": np.zeros(len(inputs.push_force_n), np.int32)}, None

        return run

    monkeypatch.setattr(mjx_rollout, "batched_rollout", fake_rollout)
    lines = []
    sc = push.get("stones-push")
    cases, results, traces = runner.run_cases(
        sc, [runner.PushTrial(seed=s) for s in (0, 1)], record_every=0, progress=lines.append
    )
    assert batches == [2] and traces is None and len(cases) == 2
    assert lines == [
        "building 2 stones-push scenes...",
        "compiling the rollout (batch 2)...",
        "simulating 2 rollouts of 5.0 s...",
    ]
    lines.clear()
    with pytest.raises(errors.GaitlabError):
        runner.run_cases(sc, [runner.PushTrial(push_onset_s=10.0)], progress=lines.append)
    assert lines == []  # a refusal comes before the first phase: one line on stderr


def test_compiled_is_the_same_computation():
    fn = functools.partial(__import__("jax").jit(lambda a, x: a * x + 1.0), jnp.float32(2.0))
    x = jnp.arange(3.0)
    np.testing.assert_array_equal(runner.compiled(fn, x)(x), fn(x))
    plain = lambda x: x  # noqa: E731
    assert runner.compiled(plain, x) is plain
