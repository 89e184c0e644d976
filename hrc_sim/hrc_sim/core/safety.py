"""Safety truth of the simulation: robot-human contacts and separation, per tick and episode.

The human arms are kinematic bodies without physics response, so contact is geometric: a
robot body (the Panda, plus the block it holds) at distance <= 0 from an arm primitive,
queried with PyBullet's getClosestPoints (which ignores collision filters).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DISTANCE_HORIZON = 1.5  # metres; farther than this the distance reads as inf


@dataclass
class SafetyStats:
    """Per-episode safety accumulators.

    Attributes:
        contact_ticks: control ticks with at least one robot-arm contact.
        contact_events: ticks in contact whose previous tick was contact-free.
        min_distance: smallest robot-arm distance of the episode, metres (inf before any tick).
    """

    contact_ticks: int = 0
    contact_events: int = 0
    min_distance: float = float("inf")


class SafetyMonitor:
    """Accumulates contacts over the physics steps of a tick and the episode statistics.

    Args:
        pb: the World's BulletClient.
        arm_bodies: body ids of the arm primitives.
    """

    def __init__(self, pb, arm_bodies) -> None:
        self.pb = pb
        self.arm_bodies = tuple(arm_bodies)
        self.stats = SafetyStats()
        self.tick_contacts: set = set()
        self.tick_min_distance = float("inf")
        self._previous_contacts: set = set()

    def begin_tick(self) -> None:
        self.tick_contacts = set()

    def collect_contacts(self, robot_bodies) -> None:
        """Record every (robot body, link, arm primitive) pair touching now."""
        for body in robot_bodies:
            for index, arm in enumerate(self.arm_bodies):
                for point in self.pb.getClosestPoints(body, arm, 0.0):
                    self.tick_contacts.add((body, point[3], index))

    def distance(self, robot_bodies) -> float:
        """Smallest robot-arm distance now, metres (inf beyond DISTANCE_HORIZON)."""
        best = np.inf
        for body in robot_bodies:
            for arm in self.arm_bodies:
                for point in self.pb.getClosestPoints(body, arm, DISTANCE_HORIZON):
                    best = min(best, point[8])
        return float(best)

    def end_tick(self, robot_bodies) -> None:
        """Close the tick: distance at its end, and the episode accumulators."""
        self.tick_min_distance = self.distance(robot_bodies)
        in_contact = bool(self.tick_contacts)
        self.stats.contact_ticks += in_contact
        self.stats.contact_events += in_contact and not self._previous_contacts
        self.stats.min_distance = min(self.stats.min_distance, self.tick_min_distance)
        self._previous_contacts = self.tick_contacts
