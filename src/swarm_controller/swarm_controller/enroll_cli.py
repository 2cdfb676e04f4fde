"""``ros2 run swarm_controller enroll ...`` — administrator and robot-side enrollment helper.

Sub-commands::

    enroll token   --state-dir D [--uses N] [--address 0x..] [--label L]
        Issue an enrollment token (stored hashed in D/tokens.jsonl) and print it.  Works
        while the controller runs: it re-reads the token log on every request.
    enroll request (--robot-key FILE | --robot-key-hex HEX) --chain-id C [--token T]
                   [--timestamp S] [--nonce N] [--command]
        Print the YAML request body for
        ``ros2 service call /swarm_controller/sign poi_interfaces/srv/Sign "<yaml>"``
        (with --command, the whole command line).  The timestamp defaults to the wall clock;
        under simulated time pass the simulated second.
    enroll keygen  --out FILE
        Create a robot key file (mode 0600) and print its address.
    enroll show    (--robot-key FILE | --robot-key-hex HEX)
        Print the address of a robot key.
"""
from __future__ import annotations

import argparse
import secrets
import shlex
import sys
import time

from eth_keys import keys

from .keystore import KeyFileError, generate_key, load_key, write_new_key
from .request import format_address, make_sign_request, parse_address

SERVICE = "/swarm_controller/sign"
SERVICE_TYPE = "poi_interfaces/srv/Sign"


class CliError(Exception):
    pass


def _robot_key(args) -> keys.PrivateKey:
    if args.robot_key_hex:
        text = args.robot_key_hex.strip()
        text = text[2:] if text.lower().startswith("0x") else text
        try:
            return keys.PrivateKey(bytes.fromhex(text))
        except Exception as exc:  # ValueError or eth_keys ValidationError
            raise CliError(f"--robot-key-hex is not a 32-byte hex secp256k1 key ({exc})") from None
    try:
        return load_key(args.robot_key)
    except KeyFileError as exc:
        raise CliError(str(exc)) from None


def cmd_token(args) -> int:
    from .enrollment import TokenStore
    from .storage import ensure_private_dir

    address = None
    if args.address:
        try:
            address = parse_address(args.address)
        except ValueError as exc:
            raise CliError(f"--address: {exc}") from None
    if args.uses < 1:
        raise CliError("--uses must be at least 1")
    try:
        store = TokenStore(ensure_private_dir(args.state_dir))
        token = store.issue(uses=args.uses, address=address, label=args.label or "")
    except (ValueError, OSError) as exc:
        raise CliError(str(exc)) from None
    print(token)
    bound = f", bound to {format_address(address)}" if address else ""
    print(f"# enrollment token for {args.uses} enrollment(s){bound}; shown once, stored hashed "
          f"in {store.path}", file=sys.stderr)
    return 0


def cmd_request(args) -> int:
    key = _robot_key(args)
    if args.chain_id < 0:
        raise CliError("--chain-id must be non-negative")
    timestamp = int(time.time()) if args.timestamp is None else args.timestamp
    if timestamp < 0:
        raise CliError("--timestamp must be non-negative")
    nonce = args.nonce or secrets.token_hex(16)
    try:
        req = make_sign_request(key, args.chain_id, timestamp, nonce, args.token or "")
    except ValueError as exc:
        raise CliError(str(exc)) from None
    body = req.to_yaml()
    if args.command:
        # double quotes, as in the docs, unless the body holds a character special inside them
        quoted = f'"{body}"' if not set(body) & set('"$`\\!') else shlex.quote(body)
        print(f"ros2 service call {SERVICE} {SERVICE_TYPE} {quoted}")
    else:
        print(body)
    return 0


def cmd_keygen(args) -> int:
    key = generate_key()
    try:
        write_new_key(args.out, key)
    except FileExistsError:
        raise CliError(f"{args.out} already exists; refusing to overwrite a key") from None
    except OSError as exc:
        raise CliError(f"cannot write {args.out}: {exc.strerror}") from None
    print(format_address(key.public_key.to_canonical_address()))
    return 0


def cmd_show(args) -> int:
    key = _robot_key(args)
    print(format_address(key.public_key.to_canonical_address()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="enroll", description="Swarm controller enrollment helper.")
    sub = parser.add_subparsers(dest="command_name", required=True, metavar="COMMAND")

    p = sub.add_parser("token", help="issue an enrollment token")
    p.add_argument("--state-dir", required=True, help="the controller's state_dir")
    p.add_argument("--uses", type=int, default=1, help="number of enrollments (default 1)")
    p.add_argument("--address", help="bind the token to this robot address (0x..)")
    p.add_argument("--label", help="free text kept with the token record")
    p.set_defaults(func=cmd_token)

    def key_args(p):
        g = p.add_mutually_exclusive_group(required=True)
        g.add_argument("--robot-key", metavar="FILE", help="robot key file (mode 0600)")
        g.add_argument("--robot-key-hex", metavar="HEX", help="robot private key as hex")

    p = sub.add_parser("request", help="print a signed Sign request body (YAML)")
    key_args(p)
    p.add_argument("--token", default="", help="enrollment token (omit if allow-listed)")
    p.add_argument("--chain-id", type=int, required=True)
    p.add_argument("--timestamp", type=int, help="controller-clock seconds (default: now)")
    p.add_argument("--nonce", help="request nonce (default: random)")
    p.add_argument("--command", action="store_true",
                   help="print the full 'ros2 service call' command line")
    p.set_defaults(func=cmd_request)

    p = sub.add_parser("keygen", help="create a robot key file (0600)")
    p.add_argument("--out", required=True, metavar="FILE")
    p.set_defaults(func=cmd_keygen)

    p = sub.add_parser("show", help="print the address of a robot key")
    key_args(p)
    p.set_defaults(func=cmd_show)
    return parser


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
        # tolerate ROS-appended arguments (ros2 run adds none, launch may add --ros-args)
        if "--ros-args" in argv:
            argv = argv[: argv.index("--ros-args")]
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CliError as exc:
        print(f"enroll {args.command_name}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
