"""Where the corridor's edges and nodes lie, from a scenario (pure, no SUMO).

The paper's world is two edges on the x axis: ``upstream`` (entry to the signal) and
``downstream`` (signal to exit).  A lane drop or an on-ramp splits the upstream road at
its point, so that a lane can be closed from there on (SUMO ``disallow="all"``) or a
ramp can join there:

    entry --approach0--> lane_end/merge --approach1--> ... --upstream--> tls --downstream--> exit

The last piece before the signal is always ``upstream`` and the lane indices are the
same on every piece (a dropped lane is closed, not removed, from its end to the
corridor's end), so corridor position,
stop line and lane index mean what they mean in the paper's world.  The ramp is a
one-lane edge ``ramp`` that joins at the ``merge`` node from below the x axis; its
route continues on the main road's pieces after the merge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

__all__ = ["EdgeSpec", "NodeSpec", "Layout", "corridor_layout", "UPSTREAM_EDGE",
           "DOWNSTREAM_EDGE", "RAMP_EDGE", "ROUTE_ID", "RAMP_ROUTE_ID"]

UPSTREAM_EDGE = "upstream"
DOWNSTREAM_EDGE = "downstream"
RAMP_EDGE = "ramp"
ROUTE_ID = "corridor"
RAMP_ROUTE_ID = "from_ramp"
#: angle at which the ramp meets the main road
RAMP_ANGLE_RAD = math.radians(20.0)
LANE_END_NODE = "lane_end"
MERGE_NODE = "merge"


@dataclass(frozen=True)
class NodeSpec:
    node_id: str
    x_m: float
    y_m: float
    node_type: str


@dataclass(frozen=True)
class EdgeSpec:
    """One edge; ``closed_lanes``: lane indices nobody may use on it."""

    edge_id: str
    from_node: str
    to_node: str
    x_from_m: float
    x_to_m: float
    lanes: int
    speed_mps: float
    closed_lanes: Tuple[int, ...] = ()
    priority: Optional[int] = None


@dataclass(frozen=True)
class Layout:
    nodes: Tuple[NodeSpec, ...]
    main_edges: Tuple[EdgeSpec, ...]        # in driving order
    ramp: Optional[EdgeSpec] = None

    @property
    def route_edges(self) -> Tuple[str, ...]:
        return tuple(e.edge_id for e in self.main_edges)

    @property
    def ramp_route_edges(self) -> Tuple[str, ...]:
        """The ramp, then the main road from the merge on (empty without a ramp)."""
        if self.ramp is None:
            return ()
        merge_x = next(n.x_m for n in self.nodes if n.node_id == MERGE_NODE)
        return (RAMP_EDGE,) + tuple(e.edge_id for e in self.main_edges if e.x_from_m >= merge_x - 1e-9)

    def edge_at(self, x_m: float) -> Tuple[EdgeSpec, float]:
        """The main edge holding ``x_m`` and the position on it (a split point belongs to
        the edge that starts there)."""
        for e in self.main_edges:
            if e.x_from_m - 1e-9 <= x_m < e.x_to_m:
                return e, x_m - e.x_from_m
        last = self.main_edges[-1]
        return last, x_m - last.x_from_m


def corridor_layout(scenario) -> Layout:
    """The nodes and edges of ``scenario``'s corridor (see the module docstring)."""
    g = scenario.geometry
    tls = scenario.signal.intersection_id
    ramp_priority = scenario.on_ramp is not None
    splits = []                                     # (x, node id, node type)
    if scenario.lane_drop is not None:
        splits.append((scenario.lane_drop.end_m, LANE_END_NODE, "priority"))
    if scenario.on_ramp is not None:
        splits.append((scenario.on_ramp.merge_m, MERGE_NODE, "priority"))
    splits.sort()
    nodes = [NodeSpec("entry", 0.0, 0.0, "priority")]
    nodes += [NodeSpec(nid, x, 0.0, ntype) for x, nid, ntype in splits]
    nodes += [NodeSpec(tls, g.signal_m, 0.0, "traffic_light"), NodeSpec("exit", g.length_m, 0.0, "priority")]
    edges = []
    main_nodes = nodes[: len(splits) + 2]           # entry, splits, tls
    for k, (a, b) in enumerate(zip(main_nodes, main_nodes[1:])):
        last = k == len(main_nodes) - 2
        closed: Tuple[int, ...] = ()
        d = scenario.lane_drop
        if d is not None and a.x_m >= d.end_m - 1e-9:
            closed = (d.lane,)
        edges.append(EdgeSpec(UPSTREAM_EDGE if last else f"approach{k}", a.node_id, b.node_id,
                              a.x_m, b.x_m, g.lanes, g.speed_limit_mps, closed,
                              2 if ramp_priority else None))
    # a dropped lane stays closed after the signal: an open one there would let netconvert
    # fan the CAV's lane out into both lanes at the stop line, and SUMO would move the
    # CAV (and everyone) into it through the junction
    edges.append(EdgeSpec(DOWNSTREAM_EDGE, tls, "exit", g.signal_m, g.length_m, g.lanes,
                          g.speed_limit_mps, edges[-1].closed_lanes, 2 if ramp_priority else None))
    ramp = None
    if scenario.on_ramp is not None:
        r = scenario.on_ramp
        start = NodeSpec("ramp_start", r.merge_m - r.length_m * math.cos(RAMP_ANGLE_RAD),
                         -r.length_m * math.sin(RAMP_ANGLE_RAD), "priority")
        nodes.append(start)
        ramp = EdgeSpec(RAMP_EDGE, start.node_id, MERGE_NODE, start.x_m, r.merge_m, 1,
                        r.speed_limit_mps, (), 1)
    return Layout(tuple(nodes), tuple(edges), ramp)
