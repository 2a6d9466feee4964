"""One closed-loop episode's outcome, for every plant."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class Episode:
    """What one seeded episode measured on the plant's own states."""

    seed: int
    filtered: bool
    # the first contact of a robot geom with an obstacle (none: no contact)
    contact_time: float | None
    # the least robot-obstacle distance (mj_geomDistance) [m]
    min_clearance: float
    # min over every physics step of h(x) = max_q h_q(x)
    min_h: float
    goals: int
    duration: float
    # sum |u_k - u_{k-1}| over the run, per second
    input_variation: float
    fallbacks: int
    # filter steps whose output carried no guarantee
    unguaranteed: int
    # the paper world (multirotor; none for the rover's maps)
    world: int | None = None
    # the robot's speed at the first contact [m/s] (0 at rest)
    contact_speed: float = 0.0
    # a first contact with a walker who came into the LiDAR's view later
    # than the robot's stopping time before it (from behind an obstacle,
    # say): the walk margin's assumption fails (``Told.stopping_time``)
    contact_unseen: bool = False

    @property
    def contact(self) -> bool:
        return self.contact_time is not None
