"""One real frame, loaded and segmented once per test session, and each detector's result
on it (the real-data tests of the plane method and of the body fit share them)."""

from affordances import io
from affordances.detect import build_environment, resolve_body
from affordances.models import AffordanceParams

BODY = resolve_body("adult-50")
_ENVS = {}
_RESULTS = {}


def detected(root, dataset, frame_id, detect_fn):
    """``(frame, env, result)`` of ``detect_fn(env, AffordanceParams(), BODY)`` on one frame
    of the dataset ``root / dataset``."""
    key = (str(root), dataset, frame_id)
    if key not in _ENVS:
        frame = io.load_frame(io.open_dataset(root / dataset), frame_id)
        _ENVS[key] = (frame, build_environment(frame.cloud, up=frame.up))
    frame, env = _ENVS[key]
    if key + (detect_fn,) not in _RESULTS:
        _RESULTS[key + (detect_fn,)] = detect_fn(env, AffordanceParams(), BODY)
    return frame, env, _RESULTS[key + (detect_fn,)]
