"""Safety truth of the simulation: robot-human contacts and separation, per tick and episode.

The human arms are kinematic bodies without physics response, so contact is geometric: a
robot body (the Panda, plus the block it holds) at distance <= 0 from an arm primitive,
queried with PyBullet's getClosestPoints (which ignores collision filters).

Speed without giving up exactness: PyBullet's narrow phase is the cost, so the World skips
a query only when a rigorous bound proves its answer. A point of the robot moves by at most
``sum_i R_i |dq_i|`` (+ the finger travel) between two configurations, where ``R_i`` bounds
the distance of every link downstream of joint i from that joint's axis (`ReachBound`, from
the kinematic chain's link offsets and the links' collision AABBs); a held block moves by at
most its centre's displacement plus its half-diagonal times its rotation angle; an arm
primitive moves by at most `points_shift`. So with the separation ``d`` known at one instant,
the separation later is in ``[d - shift, d + shift]``: a contact query is skipped while
``d - shift > CONTACT_MARGIN`` (no contact is possible; the contact set is the same as
querying every physics step). The separation is kept per (robot body, arm primitive) pair:
a pair whose lower bound exceeds another pair's upper bound cannot hold the minimum and is
not queried, and a queried pair looks only as far as the smallest upper bound ``d + shift``.
The pairs are queried lowest bound first, and a distance found tightens both for the pairs
after it (the result is exact: the closest pair is queried, and lies within its horizon).
The bounds hold only while a body is one of the robot's: a block let go loses them (it can
move unseen before it is grasped again). Bounds per link instead of per body were tried: a
tick's drift (cm at speed) covers the differences between a body's nearest links, so about as
many queries remain (docs/performance.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

DISTANCE_HORIZON = 1.5  # metres; farther than this the distance reads as inf
CONTACT_MARGIN = 0.002  # metres; a contact query runs when the bound is below this
# Added to the separation horizon so a bound that is tight to the last bit still finds the pair.
HORIZON_MARGIN = 0.005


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
        self._client = pb._client
        self.arm_bodies = tuple(arm_bodies)
        self.stats = SafetyStats()
        self.tick_contacts: set = set()
        self.tick_min_distance = float("inf")
        self._previous_contacts: set = set()
        # (robot body, arm body) -> [lower, upper] bounds on the pair's distance (`distance`).
        self._pairs: dict[tuple[int, int], list[float]] = {}
        self._bodies: list[int] = []  # the robot bodies of the last call

    def begin_tick(self) -> None:
        self.tick_contacts = set()

    def collect_contacts(self, robot_bodies) -> None:
        """Record every (robot body, link, arm primitive) pair touching now."""
        client = self._client
        for body in robot_bodies:
            for index, arm in enumerate(self.arm_bodies):
                for point in p.getClosestPoints(body, arm, 0.0, physicsClientId=client):
                    self.tick_contacts.add((body, point[3], index))

    def distance(self, robot_bodies, drift: float | None = None) -> float:
        """Smallest robot-arm distance now, metres (inf beyond DISTANCE_HORIZON).

        ``drift``: metres any robot point and any arm point moved by at most, together, since
        the last call (see the module doc); None when unknown (every pair is queried over the
        full horizon). Each (robot body, arm primitive) pair keeps bounds ``[lower, upper]``
        on its distance, widened by every drift: a pair whose lower bound exceeds the
        smallest upper bound cannot hold the minimum and is not queried; the others are
        queried as far as that smallest upper bound (the narrow phase's cost grows with the
        horizon). The closest pair is queried and lies within the horizon, so the result is
        exact. A body that leaves ``robot_bodies`` loses its bounds.
        """
        pairs = self._pairs
        if drift is None:
            pairs.clear()
        elif robot_bodies != self._bodies:
            # A body that left (a block let go) may move unseen before it comes back: its
            # bounds are void.
            for key in [key for key in pairs if key[0] not in robot_bodies]:
                del pairs[key]
        self._bodies = robot_bodies
        smallest_upper = math.inf
        for body in robot_bodies:
            for arm in self.arm_bodies:
                bounds = pairs.get((body, arm))
                if bounds is None:
                    pairs[(body, arm)] = bounds = [-math.inf, math.inf]
                elif drift:
                    bounds[0] -= drift
                    bounds[1] += drift
                if bounds[1] < smallest_upper:
                    smallest_upper = bounds[1]
        horizon = min(DISTANCE_HORIZON, smallest_upper + HORIZON_MARGIN)
        best = self._closest(robot_bodies, smallest_upper, horizon)
        if math.isinf(best) and horizon < DISTANCE_HORIZON:
            best = self._closest(robot_bodies, math.inf, DISTANCE_HORIZON)  # every pair
        return best

    def _closest(self, robot_bodies, smallest_upper: float, horizon: float) -> float:
        """Query every pair that may hold the minimum (`distance`) within ``horizon``, the
        lowest lower bound first; record each pair's distance, or ``horizon`` as its lower
        bound when it lies beyond. A distance found bounds the minimum: the pairs after it
        are skipped when they cannot be closer, and looked for only as far as it."""
        pairs, client = self._pairs, self._client
        candidates = sorted((bounds[0], body, arm, bounds) for (body, arm), bounds in
                            pairs.items() if bounds[0] <= smallest_upper
                            and body in robot_bodies)
        best = math.inf
        for lower, body, arm, bounds in candidates:
            if lower > smallest_upper:
                continue  # farther than a pair known to be closer: not the minimum
            found = math.inf
            for point in p.getClosestPoints(body, arm, horizon, physicsClientId=client):
                if point[8] < found:
                    found = point[8]
            if math.isinf(found):
                bounds[0] = horizon
            else:
                bounds[0] = bounds[1] = found
                if found < best:
                    best = found
                    if found < smallest_upper:
                        smallest_upper = found
                        horizon = min(horizon, found + HORIZON_MARGIN)
        return float(best)

    def end_tick(self, robot_bodies, drift: float | None = None) -> None:
        """Close the tick: distance at its end, and the episode accumulators."""
        self._close_tick(self.distance(robot_bodies, drift))

    def end_tick_single_query(self, robot_bodies, drift: float | None = None) -> None:
        """Close a tick whose only safety instant is its end (the kinematic World): the
        separation, then the contact pairs when it is within ``CONTACT_MARGIN``."""
        distance = self.distance(robot_bodies, drift)
        if distance <= CONTACT_MARGIN:
            self.collect_contacts(robot_bodies)
        self._close_tick(distance)

    def _close_tick(self, distance: float) -> None:
        self.tick_min_distance = distance
        in_contact = bool(self.tick_contacts)
        self.stats.contact_ticks += in_contact
        self.stats.contact_events += in_contact and not self._previous_contacts
        self.stats.min_distance = min(self.stats.min_distance, self.tick_min_distance)
        self._previous_contacts = self.tick_contacts


class ReachBound:
    """Bound on how far any point of a fixed-base robot moves between two joint states.

    ``R[i]`` is an upper bound, valid in every configuration, on the distance from joint i's
    axis of any collision point of a link downstream of it: the sum of the (constant) offsets
    between link frames along the chain, plus each link's collision AABB radius about its own
    frame, plus the full travel of prismatic joints on the way. A rotation by ``dq`` about
    the axis moves such a point by at most ``R[i] |dq|``; a translation by ``dx`` by ``dx``.

    Args:
        pb: BulletClient holding the robot (measured once, in its current configuration).
        robot: body id.
        joints: the movable joint indices the bound is evaluated over (arm, then fingers).
    """

    def __init__(self, pb, robot: int, joints) -> None:
        self.joints = tuple(joints)
        links = range(pb.getNumJoints(robot))
        info = {link: pb.getJointInfo(robot, link) for link in links}
        parent = {link: info[link][16] for link in links}
        prismatic = {link: info[link][2] == p.JOINT_PRISMATIC for link in links}
        travel = {link: abs(info[link][9] - info[link][8]) if prismatic[link] else 0.0
                  for link in links}
        frame = {link: np.array(pb.getLinkState(robot, link, computeForwardKinematics=1)[4])
                 for link in links}
        radius = {}
        for link in links:
            low, high = (np.array(v) for v in pb.getAABB(robot, link))
            centre = (low + high) / 2
            radius[link] = float(np.linalg.norm(frame[link] - centre)
                                 + np.linalg.norm(high - low) / 2)

        def reach(joint: int, link: int) -> float:
            """Chain length joint origin -> link frame (+ prismatic travel), then + radius."""
            length, current = radius[link], link
            while current != joint:
                length += travel[current]
                up = parent[current]
                length += float(np.linalg.norm(frame[current] - frame[up]))
                current = up
            return length

        def downstream(joint: int) -> list[int]:
            result = []
            for link in links:
                current = link
                while current not in (-1, joint):
                    current = parent[current]
                if current == joint:
                    result.append(link)
            return result

        self.weights = tuple(
            1.0 if prismatic[joint] else max(reach(joint, link) for link in downstream(joint))
            for joint in self.joints)

    def displacement(self, positions_a, positions_b) -> float:
        """Upper bound (metres) on any robot point's displacement between two joint states
        (sequences over ``joints``: radians for revolute, metres for prismatic joints)."""
        total = 0.0
        for weight, a, b in zip(self.weights, positions_a, positions_b, strict=True):
            total += weight * abs(a - b)
        return total


def rigid_displacement(pose_a, pose_b, radius: float) -> float:
    """Upper bound (metres) on how far any point within ``radius`` of a rigid body's origin
    moves between two poses ((position (3,), quaternion xyzw) each)."""
    (pa, (ax, ay, az, aw)), (pb_, (bx, by, bz, bw)) = pose_a, pose_b
    dot = min(1.0, abs(ax * bx + ay * by + az * bz + aw * bw))
    angle = 2.0 * math.acos(dot)
    return math.dist(pa, pb_) + radius * angle


def points_shift(points_a, points_b, forearm_length: float, forearm_radius: float) -> float:
    """Upper bound (metres) on how far any point of the arm primitives moves between two sets
    of arm keypoints ((elbow, wrist, hand-sphere centre) per arm, core/arms.arm_points): hand
    spheres by their centre's displacement, a forearm cylinder (length L, radius r) by
    ``|d centre| + (L/2 + r) |d axis|``."""
    shift = 0.0
    lever = forearm_length / 2 + forearm_radius
    dist = math.dist
    # Per arm, component by component (it runs every tick).
    for ((ex, ey, ez), (wx, wy, wz), hand_a), ((fx, fy, fz), (vx, vy, vz), hand_b) in zip(
            points_a, points_b, strict=True):
        centre = dist(((ex + wx) / 2, (ey + wy) / 2, (ez + wz) / 2),
                      ((fx + vx) / 2, (fy + vy) / 2, (fz + vz) / 2))
        length_a, length_b = dist((ex, ey, ez), (wx, wy, wz)), dist((fx, fy, fz), (vx, vy, vz))
        axis = dist(((wx - ex) / length_a, (wy - ey) / length_a, (wz - ez) / length_a),
                    ((vx - fx) / length_b, (vy - fy) / length_b, (vz - fz) / length_b))
        shift = max(shift, centre + lever * axis, dist(hand_a, hand_b))
    return shift
