"""``ros2 run experiment_manager dashboard``: the sweep queue, live runs and results in a browser.

The web side (``app``, ``cli``) reads what the sweep writes into its results directory:
``sweep-status.json`` (``status``), ``live/<run_id>.json`` (``live_state`` via ``live_feed``),
the results store, bags and the report, all through the modules that ``sweep``/``report`` use.
``status``, ``live_state`` and ``live_feed`` import no web framework (the sweep imports them).
"""
