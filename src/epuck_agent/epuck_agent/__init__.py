"""epuck_agent package: pure-Python e-puck controller (no rclpy outside ``epuck_node``).

Main entry points: :class:`epuck_agent.behaviour.Agent`, :class:`epuck_agent.config.AgentConfig`,
:mod:`epuck_agent.rules`, :mod:`epuck_agent.messages`, :mod:`epuck_agent.decision`,
:func:`epuck_agent.byzantine.assign_byzantine`.
"""
