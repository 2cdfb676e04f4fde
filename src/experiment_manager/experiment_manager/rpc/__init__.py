"""Ethereum JSON-RPC on a robot's chain: rebuild it from a bag or follow it live, answer the read methods.

- :mod:`.rebuild`: a robot's canonical chain from a finished run's bag, in a fresh py-evm chain;
- :mod:`.follow`: a running robot's chain from the swarm's sealed blocks (bounded buffer, head pinned);
- :mod:`.live`: the rclpy adapter of ``--live`` (the robot's parameters, the sealed and status topics);
- :mod:`.handlers`: the ``eth_*`` / ``net_*`` / ``web3_*`` methods on a rebuilt chain;
- :mod:`.server`: the bounded HTTP front door (uvicorn + the ``json-rpc`` library);
- :mod:`.cli`: ``ros2 run experiment_manager chain-rpc``.

Nothing here but :mod:`.live` (the ``--live`` path of the CLI) imports rclpy.
"""
