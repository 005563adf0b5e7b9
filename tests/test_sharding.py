"""Batch sharding: on 4 fake CPU devices a sweep splits each batch and gives the 1-device table."""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
from jax.sharding import PartitionSpec
from toy_backend import tiny_spec, toy_registered  # noqa: F401 (a fixture)

from gaitlab.sim import sharding
from gaitlab.sweep import engine, spec, store

pytestmark = pytest.mark.usefixtures("toy_registered")
TESTS = pathlib.Path(__file__).resolve().parent

FOUR_DEVICES = """
import os
import sys
from jax.sharding import PartitionSpec
import numpy as np
import jax
import toy_backend
from gaitlab.sim import sharding
from gaitlab.sweep import backends, engine, spec

backends.BACKENDS["toy"] = "toy_backend"
assert len(jax.local_devices()) == 4
rows = sharding.shard_rows({"x": np.arange(16.0)})["x"]
assert [s.data.shape for s in rows.addressable_shards] == [(4,)] * 4
try:
    engine.run(spec.from_dict(toy_backend.tiny_spec(batch_size=6)), sys.argv[1] + "-b6")
except ValueError as e:
    print(e)
assert not os.path.exists(sys.argv[1] + "-b6")   # validated before anything is written
manifest = engine.run(spec.from_dict(toy_backend.tiny_spec()), sys.argv[1], progress=False)
assert len(toy_backend.devices_used) == 4, toy_backend.devices_used
print(len(manifest["devices"]), "devices")
"""


@pytest.mark.slow
def test_four_devices_split_the_batch_and_give_the_one_device_table(tmp_path):
    env = {
        **os.environ,
        "JAX_PLATFORMS": "cpu",
        "XLA_FLAGS": "--xla_force_host_platform_device_count=4",
        "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get("PYTHONPATH", "")]),
    }
    four = subprocess.run(
        [sys.executable, "-c", FOUR_DEVICES, str(tmp_path / "four")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert four.returncode == 0, four.stderr
    assert four.stdout.splitlines() == [
        "batch_size: 6 does not split over 4 local devices; use a multiple of 4 (e.g. 4 or 8)",
        "4 devices",
    ]
    engine.run(spec.from_dict(tiny_spec()), tmp_path / "one", progress=False)
    one = (tmp_path / "one" / store.ROLLOUTS_FILE).read_bytes()
    assert (tmp_path / "four" / store.ROLLOUTS_FILE).read_bytes() == one


def test_shard_rows_keeps_values_and_needs_a_batch_axis():
    tree = {"a": np.arange(6), "b": np.ones((6, 2), np.float32)}
    placed = sharding.shard_rows(tree)
    assert placed["a"].sharding.spec == PartitionSpec(sharding.BATCH_AXIS)
    np.testing.assert_array_equal(placed["b"], tree["b"])
    with pytest.raises(ValueError, match="every array needs a leading batch axis"):
        sharding.shard_rows({"a": np.float32(1.0)})
