"""The Fast DDS profile every hhel process runs with, unless the user names their own.

Reliable delivery repairs a lost sample only after the writer's next heartbeat, every 3 s by
Fast DDS's default. A reader that lags (the recorder on a loaded machine, whose shared-memory
queue overflows) then misses a sample for up to 3 s, and a node that publishes its last step and
exits within that time takes the sample with it: the bag is one message short. With the profile
(fastdds_profile.xml) writers send a heartbeat every 50 ms, so the repair comes well within
the wait of a node's flush at shutdown (HhelNode.flush).

The participant's lease is 5 s (announced every second) instead of 20 s: a process that died
without leaving the graph (SIGKILL, a lost host) keeps its endpoints matched until its lease
runs out. Meanwhile the writers keep sending to its readers, which slows the rest of the graph
(measured: a four-axle run in containers stepped at 3.8 ms instead of 2.1 ms after a node was
killed), and each node's flush at shutdown waits for acknowledgements that never come. A lease
shorter than the plant's default hang_timeout (10 s) also lets the plant see an unsupervised
dead node leave the graph, and fail its axle safe, before it would end the run as hung. A node
stopped (SIGSTOP, a debugger) for longer than the lease leaves the graph too, and its axle fails
safe until it is back.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree
from collections.abc import MutableMapping
from pathlib import Path

PROFILE = Path(__file__).with_name("fastdds_profile.xml")
"""hhel's Fast DDS XML profile (default data-writer profile: the heartbeat period)."""
PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
"""Where Fast DDS looks for a profile file (2.x reads the first name)."""


def with_profile(environ: MutableMapping[str, str]) -> MutableMapping[str, str]:
    """`environ` with hhel's profile named, unless it already names a profile (the user's wins)."""
    if not any(environ.get(name) for name in PROFILE_VARIABLES):
        environ[PROFILE_VARIABLES[0]] = str(PROFILE)
    return environ


def use_profile() -> None:
    """Name hhel's profile in this process's environment (if none is named); call before rclpy.init()."""
    with_profile(os.environ)


def lease_duration() -> float:
    """[s] The participant lease of hhel's profile (its leaseDuration): how long DDS keeps a dead
    process's endpoints in the graph."""
    for element in ElementTree.parse(PROFILE).getroot().iter():
        if element.tag.endswith("leaseDuration"):
            seconds = {child.tag.rsplit("}", 1)[-1]: int(child.text) for child in element}
            return seconds["sec"] + seconds["nanosec"] * 1e-9
    raise ValueError(f"{PROFILE}: no leaseDuration")
