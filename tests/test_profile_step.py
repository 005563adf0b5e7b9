"""bench profile: kernel time by the named scope it comes from."""

import json
import subprocess
import sys

import pytest

from gaitlab.bench import profile as bench_profile

HLO = """HloModule jit_f, is_scheduled=true

%fused_computation (param_0: f32[4,4], param_1: f32[4,4]) -> f32[4,4] {
  %param_0 = f32[4,4]{1,0} parameter(0)
  %param_1 = f32[4,4]{1,0} parameter(1)
  %mul.1 = f32[4,4]{1,0} multiply(%param_0, %param_1), metadata={op_name="jit(f)/while/body/physics/mul"}
  ROOT %add.2 = f32[4,4]{1,0} add(%mul.1, %param_1), metadata={op_name="jit(f)/while/body/physics/add"}
}

ENTRY %main.1 (x.1: f32[4,4]) -> f32[4,4] {
  %x.1 = f32[4,4]{1,0} parameter(0), metadata={op_name="x"}
  %sin.0 = f32[4,4]{1,0} sine(%x.1), metadata={op_name="jit(f)/controller/vmap()/sin"}
  %loop_fusion = f32[4,4]{1,0} fusion(%sin.0, %x.1), kind=kLoop, calls=%fused_computation
  ROOT %while.3 = (f32[4,4]{1,0}, s32[]) while((f32[4,4]{1,0}, s32[]) %t), condition=%c, body=%b
}
"""  # noqa: E501 (XLA's HLO text, verbatim)


def test_instructions_carry_their_op_name_or_their_fusion_s():
    ins = bench_profile.hlo_instructions(HLO)
    assert ins["sin.0"] == ("sine", ("jit(f)/controller/vmap()/sin",))
    assert ins["loop_fusion"] == (
        "fusion",
        ("jit(f)/while/body/physics/mul", "jit(f)/while/body/physics/add"),
    )
    assert ins["while.3"][0] == "while" and ins["x.1"] == ("parameter", ("x",))
    assert bench_profile.scope_of(ins["loop_fusion"][1]) == "physics"
    assert bench_profile.scope_of(ins["sin.0"][1]) == "controller"
    assert bench_profile.scope_of(()) == bench_profile.OTHER
    assert bench_profile.scope_of(("a/freeze/x", "a/push/y", "a/push/z")) == "push"


FRAMES = """HloModule jit_g, is_scheduled=true

FileNames
1 "/src/gaitlab/bench/step.py"
2 "/src/gaitlab/sim/mjx/rollout.py"
3 "/src/gaitlab/humanoid/controller.py"
4 "/src/gaitlab/core/polygon.py"

FunctionNames
1 "functions.<locals>.pipe_one"
2 "step"
3 "tick"
4 "project"

FileLocations
1 {file_name_id=1 function_name_id=1 line=170 end_line=170 column=1 end_column=9}
2 {file_name_id=2 function_name_id=2 line=444 end_line=444 column=1 end_column=9}
3 {file_name_id=3 function_name_id=3 line=519 end_line=519 column=1 end_column=9}
4 {file_name_id=4 function_name_id=4 line=219 end_line=219 column=1 end_column=9}
5 {file_name_id=2 function_name_id=2 line=466 end_line=466 column=1 end_column=9}

StackFrames
1 {file_location_id=1 parent_frame_id=1}
2 {file_location_id=2 parent_frame_id=2}
3 {file_location_id=3 parent_frame_id=3}
4 {file_location_id=4 parent_frame_id=4}
5 {file_location_id=5 parent_frame_id=2}
6 {file_location_id=1 parent_frame_id=4}
7 {file_location_id=4 parent_frame_id=7}

%fused_computation (param_0: f32[4]) -> f32[4] {
  %param_0 = f32[4]{0} parameter(0)
  ROOT %neg.1 = f32[4]{0} negate(%param_0), metadata={op_name="jit(g)/controller/neg" stack_frame_id=3}
}

ENTRY %main.2 (x.1: f32[4]) -> f32[4] {
  %x.1 = f32[4]{0} parameter(0), metadata={stack_frame_id=1}
  %sin.0 = f32[4]{0} sine(%x.1), metadata={op_name="jit(g)/controller/sin" stack_frame_id=4}
  %cos.0 = f32[4]{0} cosine(%sin.0), metadata={op_name="jit(g)/freeze/cos" stack_frame_id=5}
  %tan.0 = f32[4]{0} tan(%cos.0), metadata={op_name="jit(g)/controller/tan" stack_frame_id=7}
  ROOT %loop_fusion = f32[4]{0} fusion(%tan.0), kind=kLoop, calls=%fused_computation, metadata={stack_frame_id=1}
}
"""  # noqa: E501 (XLA's HLO text, verbatim)


def test_kernels_carry_their_source_in_the_code():
    src = bench_profile.hlo_sources(FRAMES)
    # rollout.step is left out of a path that goes on past it, and so is the benchmark.
    assert src["sin.0"] == ("humanoid/controller.py:tick:519", "core/polygon.py:project:219")
    assert bench_profile.source_key(src["sin.0"]) == (
        "humanoid/controller.py:tick:519 > core/polygon.py:project"
    )
    assert src["cos.0"] == ("mjx/rollout.py:step:466",)  # ends in rollout.step: kept
    # The path starts inside the benchmarked function (bench/step.py): callers left out.
    assert src["tan.0"] == ("core/polygon.py:project:219",)
    # A fusion naming only the wrapper takes its fused instructions' path, under either name.
    assert src["loop_fusion"] == src["fused_computation"] == ("humanoid/controller.py:tick:519",)
    assert bench_profile.source_key(src["loop_fusion"]) == "humanoid/controller.py:tick"
    assert src["x.1"] == () and bench_profile.source_key(()) == ""
    assert bench_profile.hlo_sources(HLO) == {}  # no stack frame tables
    ins = bench_profile.hlo_instructions(FRAMES)
    events = [
        {"ph": "X", "pid": 1, "dur": d, "args": {"hlo_op": op}}
        for op, d in (("sin.0", 30.0), ("sin.0", 10.0), ("loop_fusion", 20.0))
    ]
    found = bench_profile.kernels(events, ins, sources=src)
    assert found[0]["path"] == ("humanoid/controller.py:tick:519", "core/polygon.py:project:219")
    assert [k["source"] for k in bench_profile.by_source(found, 2, 60e-6, depth=1)] == [
        "humanoid/controller.py:tick"
    ]
    assert bench_profile.by_source(found, n_steps=2, kernel_s=60e-6) == [
        {
            "scope": "controller",
            "source": "humanoid/controller.py:tick:519 > core/polygon.py:project",
            "seconds": pytest.approx(40e-6),
            "share": pytest.approx(2 / 3),
            "kernels_per_step": 1.0,
        },
        {
            "scope": "controller",
            "source": "humanoid/controller.py:tick",
            "seconds": pytest.approx(20e-6),
            "share": pytest.approx(1 / 3),
            "kernels_per_step": 0.5,
        },
    ]


def test_kernels_are_the_leaf_kernels_of_one_process():
    ins = bench_profile.hlo_instructions(HLO)
    event = lambda op, dur, pid=1: {
        "ph": "X",
        "pid": pid,
        "dur": dur,  # noqa: E731
        "args": {"hlo_op": op},
    }
    events = [
        event("sin.0", 30.0),
        event("loop_fusion", 50.0),
        event("while.3", 500.0),
        event("unknown", 7.0),
        {"ph": "M", "pid": 1, "name": "process_name"},
        event("sin.0", 10.0, pid=2),
    ]  # a second process with less kernel time
    seconds = bench_profile.by_scope(bench_profile.kernels(events, ins))
    assert seconds == pytest.approx({"controller": 30e-6, "physics": 50e-6})
    assert bench_profile.calls_by_scope(bench_profile.kernels(events, ins)) == {
        "controller": 1,
        "physics": 1,
    }
    assert [k["op"] for k in bench_profile.kernels(events, ins)] == ["loop_fusion", "sin.0"]
    # A device's process is taken over the host's, even with less time; kernels named by name.
    gpu = [
        {"ph": "M", "pid": 2, "name": "process_name", "args": {"name": "/device:GPU:0"}},
        {"ph": "X", "pid": 2, "dur": 5.0, "name": "loop_fusion"},
        {"ph": "X", "pid": 2, "dur": 4.0, "name": "fused_computation"},  # its computation
        {"ph": "X", "pid": 2, "dur": 2.0, "name": "sin_0"},  # "." as "_"
        {"ph": "X", "pid": 2, "dur": 3.0, "name": "cudaGraphKernel"},
    ]
    assert bench_profile.by_scope(bench_profile.kernels(events + gpu, ins)) == pytest.approx(
        {"controller": 12e-6, "physics": 9e-6, bench_profile.UNATTRIBUTED: 3e-6}
    )
    assert bench_profile.kernels([], ins) == []


@pytest.mark.slow
def test_a_traced_call_splits_its_kernel_time_by_scope():
    # XLA's CPU backend traces kernels only with the flag set before JAX starts: a process of
    # its own.
    code = """
import os, json
os.environ["XLA_FLAGS"] = "--xla_cpu_enable_xprof_traceme=true"
import jax, jax.numpy as jnp
from gaitlab.bench import profile as profile_step

def body(x, _):
    with jax.named_scope("controller"):
        x = jnp.sin(x) * 1.5
    with jax.named_scope("physics"):
        x = jnp.tanh(x @ x.T) * 0.01
    return x, None

x = jnp.ones((256, 256))
fn = jax.jit(lambda x: jax.lax.scan(body, x, None, length=20)[0])
compiled = fn.lower(x).compile()
compiled(x).block_until_ready()
found, wall_s = profile_step.traced_kernels(compiled, (x,))
print(json.dumps([profile_step.by_scope(found), wall_s]))
"""
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    seconds, wall_s = json.loads(out.strip().splitlines()[-1])
    assert seconds["controller"] > 0 and seconds["physics"] > 0 and wall_s > 0
    assert set(seconds) <= {"controller", "physics", bench_profile.OTHER}


def test_a_row_prints_its_scopes_and_top_kernels():
    row = dict(
        batch=4,
        stones=16,
        solver_iterations=4,
        contact_cap=16,
        strategy="full",
        n_steps=10,
        wall_s=1.0,
        wall_per_env_step_s=0.025,
        traced_s=2.0,
        kernel_s=1.5,
        kernels_per_step=7.0,
        scopes={
            "physics": {"seconds": 1.0, "share": 2 / 3, "kernels_per_step": 5.0},
            "controller": {"seconds": 0.5, "share": 1 / 3, "kernels_per_step": 2.0},
        },
        raw=dict(
            wall_s=0.8, wall_per_env_step_s=0.02, traced_s=1.5, kernel_s=0.9, kernels_per_step=4.0
        ),
        sources=[
            {
                "scope": "physics",
                "source": "forward.py:step",
                "seconds": 1.0,
                "share": 2 / 3,
                "kernels_per_step": 5.0,
            },
            {
                "scope": "controller",
                "source": "controller.py:tick:519 > gait.py:advance",
                "seconds": 0.5,
                "share": 1 / 3,
                "kernels_per_step": 2.0,
            },
        ],
        top_kernels=[{"op": "loop_fusion", "scope": "physics", "seconds": 1.0, "calls": 3}],
    )
    text = bench_profile.format_row(row)
    assert "2.500e-02 s per env-step, 7 kernels per step" in text
    assert "raw MJX: call 0.800 s (1.500 s traced), kernels 0.900 s; 2.000e-02" in text
    assert "controller  0.333     0.500          2.0" in text
    assert (
        "the controller's sources with the most time: controller.py:tick:519 > "
        "gait.py:advance (0.333, 2.0/step)"
    ) in text
    assert text.endswith("loop_fusion (physics, 1.000 s)")
