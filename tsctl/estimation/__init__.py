"""State estimation on the controller's side: a model-based observer with delay compensation."""

from .observed import ObservedController, observed
from .observer import DEFAULT_BANDWIDTH, ObserverOptions, StateObserver, observer_gains

__all__ = [
    "DEFAULT_BANDWIDTH",
    "ObservedController",
    "ObserverOptions",
    "StateObserver",
    "observed",
    "observer_gains",
]
