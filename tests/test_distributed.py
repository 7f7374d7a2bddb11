"""A batch sharded over several (forced host) devices equals the one-device batch."""

import json
import os
import subprocess
import sys

import numpy as np

from wallbot_mjx.design import Design
from wallbot_mjx.rollout import RunConfig
from wallbot_mjx.simulate import simulate_batch

DESIGNS = [Design.baseline().replace(a1_m=0.06 + 0.005 * i, cup_diameter_m=0.035 + 0.002 * i) for i in range(6)]
CONFIG = RunConfig(duration_s=0.4, hold=True)
SHARDED_RUN = """
import json, sys, numpy as np
import wallbot_mjx, jax
from wallbot_mjx.design import Design
from wallbot_mjx.rollout import RunConfig
from wallbot_mjx.simulate import simulate_batch
designs = [Design.from_dict(d) for d in json.loads(sys.argv[1])]
out, _ = simulate_batch(designs, [90.0, 30.0], RunConfig(duration_s=0.4, hold=True))
print(json.dumps({"devices": len(jax.local_devices()), **{k: np.asarray(v).tolist() for k, v in out.items()}}))
"""


def test_four_device_sharding_equals_one_device():
    env = dict(os.environ, XLA_FLAGS=os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=4")
    run = subprocess.run([sys.executable, "-c", SHARDED_RUN, json.dumps([d.to_dict() for d in DESIGNS])],
                         capture_output=True, text=True, env=env, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    sharded = json.loads(run.stdout.strip().splitlines()[-1])
    assert sharded.pop("devices") == 4
    single, _ = simulate_batch(DESIGNS, [90.0, 30.0], CONFIG)
    for key, value in single.items():
        # Same per-design program on every device: equal to the last bit, in the same order.
        np.testing.assert_array_equal(np.asarray(sharded[key], value.dtype), value, err_msg=key)
