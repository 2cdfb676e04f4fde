"""What watches a sweep's runs besides the recorder: observers the caller passes in.

An observer is a picklable callable ``observer(run, plan, out_dir, extra_nodes) -> (extra_nodes,
finish)``: it wraps the runner's ``extra_nodes`` factory with nodes of its own and may return a
``finish(outcome)`` to be told how the run ended. The dashboard's live feed
(:func:`experiment_manager.live.feed.live_feed_observer`) and the Foxglove bridge
(:class:`experiment_manager.live.foxglove_bridge.FoxgloveObserver`) are observers: the sweep
command chooses them, so the sweep package never imports the live one (live reads the sweep,
not the reverse).
"""
from __future__ import annotations

from typing import Any, Callable, List, Optional, Sequence, Tuple

ExtraNodes = Optional[Callable[[Any], List[Any]]]
Finish = Optional[Callable[[Any], None]]
RunObserver = Callable[[Any, Any, str, ExtraNodes], Tuple[ExtraNodes, Finish]]


def attach_observers(observers: Sequence[RunObserver], run: Any, plan: Any, out_dir: str,
                     extra: ExtraNodes) -> Tuple[ExtraNodes, List[Callable[[Any], None]]]:
    """``extra`` wrapped by each observer in turn, and the finishers they returned, in that order."""
    finishers = []
    for observer in observers:
        extra, finish = observer(run, plan, out_dir, extra)
        if finish is not None:
            finishers.append(finish)
    return extra, finishers


__all__ = ["ExtraNodes", "Finish", "RunObserver", "attach_observers"]
