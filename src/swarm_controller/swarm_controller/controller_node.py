"""Thin rclpy node around :class:`swarm_controller.controller.SwarmController`.

Node ``swarm_controller`` (names are private, so ``/swarm_controller/...`` without a namespace):

* service ``~/sign`` (``poi_interfaces/srv/Sign``): enrollment -> certificate;
* service ``~/get_public_key`` (``poi_interfaces/srv/GetPublicKey``): informational only,
  robots take the controller address from their configuration (genesis), never from here;
* service ``~/revoke`` (``poi_interfaces/srv/Revoke``): needs ``admin_token``;
* topic ``~/revocations`` (``poi_interfaces/msg/RevocationList``, reliable, transient local,
  depth 1): the signed list, published at start and whenever it changes;
* topic ``~/evidence`` (``poi_interfaces/msg/EquivocationEvidence``, subscribed): two headers
  sealed by one robot at one height; checked by the controller, which then revokes the robot.

Parameters: ``key_file`` (default ``<state_dir>/controller.key``), ``state_dir`` (default
``~/.ros/swarm_controller``), ``chain_id``, ``validity_s``, ``allow_list`` (string array of
0x addresses), ``open_enrollment`` (bool, default false), ``max_clock_skew_s``,
``admin_token`` (empty = revoke service refuses everything), ``key_seed`` (simulation only:
derive the key deterministically when the key file does not exist yet), ``fsync`` (bool).

"now" is the node clock in whole seconds (simulated time when ``use_sim_time`` is set).  A
simulated clock that has never read above 0 may be one not yet fed by ``/clock`` (a controller
restarted mid-run): until it moves, requests stamped after it are refused as ``clock not
ready``, which clients retry (a run's first enrollments are stamped 0 and pass).
Bad requests are answered ``ok=false`` with the reason; a callback never raises.
"""
from __future__ import annotations

import hmac
import os
import sys
from pathlib import Path

import rclpy
import rclpy.executors
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .controller import SwarmController
from .request import SignRequestData

__all__ = ["SwarmControllerNode", "build_node", "main", "REVOCATIONS_QOS"]

REVOCATIONS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

DEFAULT_STATE_DIR = "~/.ros/swarm_controller"


class SwarmControllerNode(Node):
    def __init__(self, node_name: str = "swarm_controller", *,
                 controller: SwarmController | None = None, **node_kwargs) -> None:
        super().__init__(node_name, **node_kwargs)
        from poi_interfaces.msg import RevocationList as RevocationListMsg
        from poi_interfaces.srv import GetPublicKey, Revoke, Sign

        self._RevocationListMsg = RevocationListMsg
        p = self._declare_parameters()
        self._admin_token: str = p["admin_token"]
        if controller is None:
            state_dir = Path(os.path.expanduser(p["state_dir"] or DEFAULT_STATE_DIR))
            key_file = Path(os.path.expanduser(p["key_file"])) if p["key_file"] \
                else state_dir / "controller.key"
            controller = SwarmController(
                state_dir=state_dir,
                key_file=key_file,
                chain_id=p["chain_id"],
                validity_s=p["validity_s"],
                allow_list=p["allow_list"],
                open_enrollment=p["open_enrollment"],
                max_clock_skew_s=p["max_clock_skew_s"],
                key_seed=p["key_seed"] or None,
                fsync=p["fsync"],
            )
        self.controller = controller

        self._rev_pub = self.create_publisher(RevocationListMsg, "~/revocations", REVOCATIONS_QOS)
        self.create_service(Sign, "~/sign", self._on_sign)
        self.create_service(GetPublicKey, "~/get_public_key", self._on_get_public_key)
        self.create_service(Revoke, "~/revoke", self._on_revoke)
        from poi_interfaces.msg import EquivocationEvidence

        self.evidence_counts = {"accepted": 0, "invalid": 0, "internal_error": 0}
        self.create_subscription(EquivocationEvidence, "~/evidence", self._on_evidence, 50)
        self._published_version: int | None = None
        self._clock_set = not self.get_parameter("use_sim_time").value
        self.publish_revocations()

        c = self.controller
        self.get_logger().info(
            f"controller {c.address_hex} chain_id={c.chain_id} validity_s={c.validity_s} "
            f"allow_list={len(c.policy.allow_list)} open_enrollment={c.policy.open_enrollment} "
            f"max_clock_skew_s={c.policy.max_clock_skew_s} key "
            f"{'created' if c.key_created else 'loaded'} ({c.key_file}), "
            f"{len(c.issued)} certificate(s) issued, revocation list v{c.revocation_list.version}"
            + ("" if self._admin_token else "; revoke disabled (no admin_token)")
        )

    # -- parameters --------------------------------------------------------------------------
    def _declare_parameters(self) -> dict:
        defaults = {
            "key_file": "",
            "state_dir": "",
            "chain_id": 1337,  # poi_chain.genesis.DEFAULT_CHAIN_ID
            "validity_s": 3600,
            "open_enrollment": False,
            "max_clock_skew_s": 30,
            "admin_token": "",
            "key_seed": "",
            "fsync": True,
        }
        out = {}
        for name, default in defaults.items():
            out[name] = self.declare_parameter(name, default).value
        self.declare_parameter("allow_list", Parameter.Type.STRING_ARRAY)
        try:
            out["allow_list"] = list(self.get_parameter("allow_list").value or [])
        except ParameterUninitializedException:
            out["allow_list"] = []
        return out

    # -- helpers -----------------------------------------------------------------------------
    def now_s(self) -> int:
        return self.get_clock().now().nanoseconds // 1_000_000_000

    def clock_set(self) -> bool:
        """False until a simulated clock has moved off 0 (then latched)."""
        if not self._clock_set and self.get_clock().now().nanoseconds > 0:
            self._clock_set = True
        return self._clock_set

    def publish_revocations(self, force: bool = False) -> None:
        rl = self.controller.revocation_list
        if not force and self._published_version == rl.version:
            return
        msg = self._RevocationListMsg()
        msg.version = rl.version
        msg.data = self.controller.revocation_list_bytes()
        self._rev_pub.publish(msg)
        self._published_version = rl.version

    # -- callbacks ---------------------------------------------------------------------------
    def _on_sign(self, request, response):
        try:
            req = SignRequestData(
                robot_address=str(request.robot_address),
                chain_id=int(request.chain_id),
                timestamp=int(request.timestamp),
                nonce=str(request.nonce),
                signature=bytes(request.signature),
                enrollment_token=str(request.enrollment_token),
            )
            result = self.controller.sign(req, self.now_s(), clock_ready=self.clock_set())
        except Exception as exc:  # never let a request crash the node
            self.get_logger().error(f"sign: internal error: {exc!r}")
            response.ok = False
            response.error = f"internal error: {exc}"
            response.controller_address = self.controller.address_hex
            return response
        response.ok = result.ok
        response.error = result.error
        response.certificate = result.certificate
        response.controller_address = result.controller_address
        response.expiry = result.expiry
        response.serial = result.serial
        if result.ok:
            self.get_logger().info(
                f"enrolled {req.robot_address}: serial {result.serial}, expiry {result.expiry}")
        else:
            self.get_logger().warning(f"refused {request.robot_address!r}: {result.error}")
        return response

    def _on_get_public_key(self, request, response):
        response.public_key = self.controller.public_key()
        response.address = self.controller.address_hex
        return response

    def _on_revoke(self, request, response):
        response.ok = False
        response.version = self.controller.revocation_list.version
        try:
            if not self._admin_token:
                response.error = "revoke disabled: the controller has no admin_token configured"
            elif not hmac.compare_digest(str(request.admin_token).encode(),
                                         self._admin_token.encode()):
                response.error = "unauthorized: wrong admin_token"
            else:
                result = self.controller.try_revoke(
                    str(request.robot_address), int(request.serial), str(request.reason),
                    self.now_s())
                response.ok = result.ok
                response.error = result.error
                response.version = result.version
                response.revocation_list = result.revocation_list
                if result.changed:
                    self.get_logger().warning(
                        f"revoked {request.robot_address} serial {request.serial or 'all'} "
                        f"({request.reason!r}): revocation list v{result.version}")
                    self.publish_revocations()
        except Exception as exc:
            self.get_logger().error(f"revoke: internal error: {exc!r}")
            response.ok = False
            response.error = f"internal error: {exc}"
        if not response.ok:
            self.get_logger().warning(f"revoke refused: {response.error}")
        return response

    def _on_evidence(self, msg) -> None:
        """Equivocation evidence from a robot: hostile bytes, counted, never raised."""
        try:
            result = self.controller.handle_equivocation(bytes(msg.header_a), bytes(msg.header_b),
                                                         self.now_s())
        except Exception as exc:
            self.evidence_counts["internal_error"] += 1
            self.get_logger().error(f"evidence: internal error: {exc!r}")
            return
        if not result.ok:
            self.evidence_counts["invalid"] += 1
            self.get_logger().warning(f"evidence from robot {msg.robot_id} refused: {result.error}")
            return
        self.evidence_counts["accepted"] += 1
        if result.changed:
            self.get_logger().warning(
                f"revoked 0x{result.signer.hex()} for equivocation at #{result.number} "
                f"(reported by robot {msg.robot_id}): revocation list v{result.version}")
            self.publish_revocations()


def build_node(parameters: dict | None = None, *, controller: SwarmController | None = None,
               node_name: str = "swarm_controller", **node_kwargs) -> SwarmControllerNode:
    """Create the node for composition into a shared executor.

    ``parameters`` is a plain dict (``{"chain_id": 7, "use_sim_time": True, ...}``) turned into
    parameter overrides; ``controller`` lets a runner pass a ready :class:`SwarmController`
    (e.g. one it has already issued tokens from).  rclpy must be initialised.
    """
    overrides = list(node_kwargs.pop("parameter_overrides", []) or [])
    for name, value in (parameters or {}).items():
        if name == "allow_list":
            overrides.append(Parameter(name, Parameter.Type.STRING_ARRAY, list(value)))
        else:
            overrides.append(Parameter(name, value=value))
    return SwarmControllerNode(node_name, controller=controller,
                               parameter_overrides=overrides, **node_kwargs)


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = SwarmControllerNode()
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    except rclpy.executors.ExternalShutdownException:
        pass
    except Exception as exc:  # startup errors (unsafe key file, wrong state dir...)
        print(f"swarm_controller: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
