"""Spreading a sweep over every local device and over hosts, with JAX's own runtime.

Devices: the designs axis of a batch is cut over a 1-D mesh of `jax.local_devices()`
(padded to a multiple of their number by repeating the last design), the template is
replicated, and jit's partitioner runs each device's share; the number of devices is
discovered, never assumed. Hosts: JAX's multi-controller runtime
(`jax.distributed.initialize`) says which process this is and how many there are; each
process takes every n-th chunk of the sweep and writes it to the shared results folder,
so the sweep's resume logic holds across hosts: a host that dies leaves only its
unfinished chunks, which any later run picks up.
"""

from __future__ import annotations

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "designs"


def local_mesh(devices=None) -> Mesh:
    """Returns a 1-D mesh over `devices` (default: every device of this process)."""
    return Mesh(np.array(list(devices or jax.local_devices())), (AXIS,))


def padded_size(n: int, mesh: Mesh) -> int:
    """Returns n rounded up to a multiple of the mesh's devices."""
    k = mesh.devices.size
    return -(-n // k) * k


def shard_designs(tree, mesh: Mesh):
    """Puts every leaf's leading (designs) axis across the mesh."""
    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec(AXIS)))


def replicate(tree, mesh: Mesh):
    """Puts every leaf whole on every device of the mesh."""
    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec()))


def initialize(coordinator: str | None, processes: int, process_id: int) -> None:
    """Joins the multi-controller runtime when a sweep runs on several hosts (processes > 1)."""
    if processes < 1:
        raise ValueError(f"processes: must be >= 1 (the hosts taking part), got {processes}")
    if not 0 <= process_id < processes:
        raise ValueError(f"process_id: must be in [0, {processes}), got {process_id}")
    if processes > 1:
        if not coordinator:
            raise ValueError("coordinator: a HOST:PORT that every process reaches is needed with --processes > 1")
        jax.distributed.initialize(coordinator_address=coordinator, num_processes=processes, process_id=process_id)


def my_chunks(n_chunks: int) -> list[int]:
    """Returns the chunks this process computes: every process_count-th, starting at its index."""
    return list(range(jax.process_index(), n_chunks, jax.process_count()))
