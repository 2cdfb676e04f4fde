"""The environment of a subprocess that runs the in-tree packages (src/*/ on PYTHONPATH) in its own
ROS domain with loopback discovery (test_chain_rpc, test_chain_rpc_live)."""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def src_env(domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=os.environ.get("ROS_LOG_DIR", "/tmp/roslog"),
               AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix)
    paths = [str(p) for p in sorted((ROOT / "src").iterdir()) if (p / "setup.py").exists()]
    env["PYTHONPATH"] = os.pathsep.join(paths + [env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env
