"""``ros2 run experiment_manager dashboard``: the sweep queue, live runs and results in a browser.

The web side (``app``, ``cli``) reads what the sweep writes into its results directory:
``sweep-status.json`` (``experiment_manager.sweep.status``), ``live/<run_id>.json``
(``experiment_manager.live``), the results store, bags and the report, all through the modules
that ``sweep``/``report`` use. The sweep never imports the dashboard.
"""
