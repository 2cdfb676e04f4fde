"""From one RunSpec to the parameters of every node of that run (pure, no ROS).

Both isolation modes start nodes from the same plan, so a composed run and a
one-process-per-node run follow the same protocol and give the same result rows.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from epuck_agent.byzantine import assign_byzantine
from epuck_agent.config import CHAIN_APPROACHES as BLOCKCHAIN_APPROACHES  # noqa: F401 (re-exported)

WHITE, BLACK = 0, 1


@dataclass(frozen=True)
class RunPlan:
    run_id: str
    arena: Dict[str, Any]
    robots: List[Dict[str, Any]]  # one dict per robot, robot_id included
    controller: Optional[Dict[str, Any]] = None
    majority: int = WHITE
    byzantine_ids: tuple = field(default_factory=tuple)

    def node_parameters(self) -> Dict[str, Dict[str, Any]]:
        """Parameters per node name, as a --params-file would hold them."""
        nodes = {"arena": dict(self.arena)}
        for robot in self.robots:
            nodes[f"epuck_{robot['robot_id']}"] = dict(robot)
        if self.controller is not None:
            nodes["swarm_controller"] = dict(self.controller)
        return nodes


def initial_opinions(robots: int) -> Dict[int, int]:
    """Half white, half black (Valentini / Strobel), alternating by id so any prefix is balanced."""
    return {i: (WHITE if i % 2 == 0 else BLACK) for i in range(robots)}


def plan_run(spec, state_dir: Optional[str] = None) -> RunPlan:
    opinions = initial_opinions(spec.robots)
    byz = set()
    if spec.byzantine:
        byz = set(assign_byzantine(opinions, spec.byzantine, spec.byzantine_style, spec.seed))
    arena = {
        "robots": spec.robots,
        "black_share": float(spec.black_share),
        "seed": int(spec.seed),
        "comm_range": float(spec.comm_range),
        "radio_loss": float(spec.radio_loss),
        "max_speed": float(spec.max_speed),
        "max_time": float(spec.max_time),
        "stop_on_consensus": True,
    }
    arena.update(spec.arena)
    robots = []
    for rid in range(spec.robots):
        robot = {
            "robot_id": rid,
            "rule": spec.rule,
            "seed": int(spec.seed),
            "initial_opinion": opinions[rid],
            "byzantine": rid in byz,
            "byzantine_style": int(spec.byzantine_style) if rid in byz else 0,
            "max_speed_m_s": float(spec.max_speed),
            "approach": spec.approach,
        }
        robot.update(spec.agent)
        if spec.approach in BLOCKCHAIN_APPROACHES:
            robot["contract"] = spec.contract
            robot["robots"] = spec.robots
            chain = dict(spec.chain)
            boost = chain.pop("hash_budget_by_robot", None) or {}
            robot.update({f"chain_{k}": v for k, v in chain.items()})
            if rid in {int(k) for k in boost}:
                robot["chain_hash_budget"] = int({int(k): v for k, v in boost.items()}[rid])
        robots.append(robot)
    controller = None
    if spec.approach == "poi":
        from epuck_agent.chain_adapter import robot_key
        from poi_chain.testkit import address

        # The robots of this run are on the allow-list; enrollment stays authenticated.
        allow = ["0x" + address(robot_key(int(spec.seed), i)).hex() for i in range(spec.robots)]
        controller = {"allow_list": allow, "key_seed": f"controller/{spec.seed}", "use_sim_time": True,
                      "validity_s": int(spec.max_time) + 3600, "state_dir": state_dir or "", "key_file": ""}
    majority = BLACK if spec.black_share > 0.5 else WHITE
    return RunPlan(spec.run_id, arena, robots, controller, majority, tuple(sorted(byz)))


# Robot parameters that are the node's own, not AgentConfig fields.
ROBOT_NODE_KEYS = ("approach", "contract", "robots")
ARENA_NODE_KEYS = ("max_time", "stop_on_consensus", "pace", "observer_period_ticks", "robot_timeout_s")
_ARENA_SHORT = {"robots": "robot_count", "comm_range": "comm_range_m", "radio_loss": "radio_loss_prob",
                "max_speed": "max_speed_m_s"}


def arena_config_kwargs(plan: RunPlan) -> Dict[str, Any]:
    """The ArenaConfig the arena node builds from the plan's parameters."""
    return {_ARENA_SHORT.get(k, k): v for k, v in plan.arena.items() if k not in ARENA_NODE_KEYS}


def check_plan(plan: RunPlan) -> None:
    """Build every component's config from the plan, so a bad value stops the sweep before
    any run starts, with the component's own error naming the key and value."""
    from arena_sim.config import ArenaConfig
    from epuck_agent.config import AgentConfig

    ArenaConfig(**arena_config_kwargs(plan))
    for robot in plan.robots:
        AgentConfig.from_mapping({k: v for k, v in robot.items()
                                  if k not in ROBOT_NODE_KEYS and not k.startswith("chain_")})
