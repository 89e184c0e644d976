"""The second example cell (cells/narrow_table.yaml: a narrower table, the bin at +y) through the
real graph: sim_node, motion_server and task_planner all given its cell_file run an episode,
and the picked blocks end in that cell's bin without a contact."""

from __future__ import annotations

import numpy as np
import pytest
from hrc_domain.scene import CELLS_DIR, load_cell

pytestmark = [pytest.mark.graph, pytest.mark.slow]

CELL_FILE = str(CELLS_DIR / "narrow_table.yaml")


def test_an_episode_on_the_narrow_cell_drops_blocks_in_its_bin(ros_graph, ros_peer):
    from hrc_interfaces.msg import StepRecord, TaskObject, TaskObjectArray

    cell = load_cell(CELL_FILE)
    records = ros_peer.collect(StepRecord, "/task_planner/steps")
    tasks = ros_peer.collect(TaskObjectArray, "/sim/tasks")
    ros_graph.start("hrc_sim", "sim_node", params={
        "clock_mode": "sync", "camera_rate": 0.0, "markers_rate": 0.0, "cell_file": CELL_FILE,
        "human.model": "static"})
    ros_graph.start("hrc_motion", "motion_server",
                    params={"planner": "RRTConnect", "planning_iterations": 2000,
                            "latency_charge": "fixed", "cell_file": CELL_FILE},
                    remaps={"/perception/human_arms": "/sim/human_arms",
                            "/perception/tasks": "/sim/tasks"})
    planner = ros_graph.start("hrc_task_rl", "task_planner", params={
        "strategy": "sequential", "episodes": 1, "seed": 3, "num_blocks": 4, "num_to_pick": 2,
        "max_steps": 4, "human_model": "static", "cell_file": CELL_FILE})
    exited = ros_graph.wait_any_exit(timeout=600.0)
    assert exited is planner, "a node died or the episode did not finish: " + (
        exited.log_text()[-3000:] if exited else planner.log_text()[-3000:])
    assert planner.poll() == 0, planner.log_text()[-3000:]
    ros_peer.wait_for(lambda: len(records) >= 2, 10.0, "step records")

    low, high = np.array(cell.workspace_low), np.array(cell.workspace_high)
    for r in records:  # the action map covers this cell's workspace
        assert np.all(low <= (r.action_x, r.action_y)) and np.all((r.action_x, r.action_y)
                                                                  <= high)
    assert sum(r.achieved for r in records) == 2, [(r.task_id, r.achieved) for r in records]
    assert sum(r.contacts for r in records) == 0

    picked = {r.task_id for r in records if r.achieved}
    last = tasks[-1]
    in_bin = {o.id: o for o in last.objects if o.state == TaskObject.STATE_IN_BIN}
    assert picked <= set(in_bin), f"picked {picked}, in the bin {sorted(in_bin)}"
    half = np.array(cell.bin_size[:2]) / 2
    for block_id in picked:  # in this cell's bin (+y), not where the default cell has it
        xy = np.array([in_bin[block_id].pose.position.x, in_bin[block_id].pose.position.y])
        assert np.all(np.abs(xy - cell.bin_center) <= half), (block_id, xy)
