"""The executor's multi-machine path: a two-node Ray cluster, one node killed mid-run, the rows still the serial run's.

The cluster is started inside the test (``ray.cluster_utils.Cluster``: a head node and a worker node, one
CPU each, as two machines would be). When the first cell has been written, the worker node is removed;
the tasks it was running are retried on the head node, and the run ends with every cell, whose rows
(wall time aside) equal those of a serial run bit for bit.
"""

from __future__ import annotations

import threading
import time

import pytest

from brhl_benchmarks.execute import run_cells
from brhl_benchmarks.protocol import Protocol
from brhl_benchmarks.results import merge

pytestmark = [pytest.mark.integration, pytest.mark.slow]

PROTOCOL = Protocol(("pd", "open_closed_ilc"), ("white_noise", "sensor_noise"), (0, 1, 2), 6)


def _rows(out, cells) -> list[str]:
    return [repr({k: v for k, v in r.items() if k != "wall_s"}) for r in merge(out, cells)]


def test_a_node_killed_mid_run_leaves_the_rows_of_a_serial_run(tmp_path) -> None:
    ray = pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    ray.shutdown()  # a local Ray that another test started would take the place of the cluster
    cells = PROTOCOL.cells()
    serial = tmp_path / "serial"
    run_cells(cells, serial, workers=1, progress=False)
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    worker = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    out = tmp_path / "cluster"
    killed: dict[str, int] = {}

    def kill_after_the_first_cell() -> None:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            done = len(list((out / "cells").glob("*.csv"))) if (out / "cells").is_dir() else 0
            if done:
                cluster.remove_node(worker, allow_graceful=False)
                killed["cells_done"] = done
                return
            time.sleep(0.05)

    killer = threading.Thread(target=kill_after_the_first_cell)
    try:
        ray.init(address=cluster.address, log_to_driver=False)
        killer.start()
        counts = run_cells(cells, out, workers=2, executor="ray", ray_address=cluster.address, progress=False)
        killer.join()
        nodes_left = len(cluster.list_all_nodes())
    finally:
        ray.shutdown()
        cluster.shutdown()
    assert "cells_done" in killed and killed["cells_done"] < len(cells), f"no node killed mid-run: {killed}"
    assert nodes_left == 1  # the head alone finished the run
    assert counts["run"] == len(cells)
    assert _rows(out, cells) == _rows(serial, cells)
