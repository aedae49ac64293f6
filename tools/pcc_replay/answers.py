"""Which configuration answers which target, and the latency of each stage:
one implementation for `report` and `compare`."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from .lcmtypes import configuration_t

STAGES = ("end_to_end", "transport", "wait_for_tick", "solve", "publish", "return_transport")


@dataclass
class Answer:
    """What a target got: the first configuration with its seq that decides it
    (not SEARCHING: while a search runs off the tick the daemon holds, and
    the tick that takes its answer decides), and the first that says OK (its
    latency), with the time that one arrived [us]."""
    first: configuration_t
    first_arrival: int
    ok: Optional[configuration_t] = None
    ok_arrival: Optional[int] = None


def match(targets: Dict[int, tuple], configs: List[Tuple[int, configuration_t]]) -> Dict[int, Answer]:
    """targets: seq -> (sent [us], target_pose_t); configs: (arrival [us], configuration_t) in arrival order."""
    out: Dict[int, Answer] = {}
    for arrival, c in configs:
        if c.target_seq < 0 or c.target_seq not in targets:
            continue
        a = out.get(c.target_seq)
        if a is None:
            a = out[c.target_seq] = Answer(c, arrival)
        elif a.first.status == configuration_t.SEARCHING and c.status != configuration_t.SEARCHING:
            a.first, a.first_arrival = c, arrival
        if a.ok is None and c.status == configuration_t.OK:
            a.ok, a.ok_arrival = c, arrival
    return out


def stages(targets: Dict[int, tuple], answers: Dict[int, Answer]) -> Dict[str, Dict[int, float]]:
    """Per stage, seq -> latency [us] of each target's first OK answer (the
    solve's stages only when a solve ran on that answer's tick)."""
    st: Dict[str, Dict[int, float]] = {k: {} for k in STAGES}
    for seq, a in sorted(answers.items()):
        c, arrival = a.ok, a.ok_arrival
        if c is None or arrival is None:
            continue
        sent_us, t = targets[seq]
        st["end_to_end"][seq] = arrival - sent_us
        st["transport"][seq] = c.target_receive_utime - t.utime
        st["return_transport"][seq] = arrival - c.utime
        if c.solve_start_utime > 0:
            st["wait_for_tick"][seq] = c.solve_start_utime - c.target_receive_utime
            st["solve"][seq] = c.solve_ns * 1e-3
            st["publish"][seq] = c.utime - c.solve_start_utime - c.solve_ns * 1e-3
    return st
