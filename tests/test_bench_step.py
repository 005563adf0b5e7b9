"""`bench step` times raw MJX (a) along the pipeline's own trajectory (README, Performance)."""

import numpy as np

from gaitlab import bench_step, robot


def test_raw_mjx_replays_the_pipelines_trajectory():
    # 100 steps from 0.45 s: the lift-off and the push's onset at 0.6 s (forces 0 and 450 N).
    fns = bench_step._functions(bench_step.Config(batch=2, stones=8), n_steps=100)
    (raw, raw_args), (pipe, pipe_args) = fns["raw"], fns["pipe"]
    qpos_raw, qpos_pipe = np.asarray(raw(*raw_args)), np.asarray(pipe(*pipe_args))
    assert qpos_raw.shape == (2, robot.NQ) and np.all(np.isfinite(qpos_raw))
    np.testing.assert_allclose(qpos_raw, qpos_pipe, rtol=0, atol=1e-6)
