"""Tests of the Rerun recording: written headless, read back, entities found."""

from __future__ import annotations

from rerun.chunk import RrdReader

from tactgp.logging import (
    CONTACTS_ENTITY,
    FORCES_ENTITY,
    LINKS_ENTITY,
    OBJECTS_ENTITY,
    TABLE_ENTITY,
    TIPS_ENTITY,
    WORKSPACE_ENTITY,
    RobotLogger,
)
from tactgp.robot.robot import TactileRobot
from tactgp.robot.scene import PlacedObject, Scene


def test_rrd_written_and_read_back(tmp_path):
    path = tmp_path / "run" / "robot.rrd"
    logger = RobotLogger(path, recording_id="test")
    robot = TactileRobot(Scene([PlacedObject("glass_block", (0.3, 0.5), 0.0)]), logger=logger)
    robot.probe("X+", (0.5, 0.03), mode="dynamic")
    robot.probe("X+", (0.9, 0.03), mode="geometric")
    logger.close()
    assert path.exists() and path.stat().st_size > 0
    chunks = list(RrdReader(path).stream())
    entities = {c.entity_path.lstrip("/") for c in chunks}
    for e in (TABLE_ENTITY, WORKSPACE_ENTITY, f"{OBJECTS_ENTITY}/glass_block",
              CONTACTS_ENTITY, f"{FORCES_ENTITY}/A", f"{TIPS_ENTITY}/A"):
        assert e in entities, (e, sorted(entities))
    assert any(e.startswith(LINKS_ENTITY) for e in entities)
    static = {c.entity_path.lstrip("/") for c in chunks if c.is_static}
    assert TABLE_ENTITY in static and f"{OBJECTS_ENTITY}/glass_block" in static
    forces = [c for c in chunks if c.entity_path.lstrip("/") == f"{FORCES_ENTITY}/A"]
    assert sum(c.num_rows for c in forces) > 100
    assert all("sim_time" in c.timeline_names for c in forces)
