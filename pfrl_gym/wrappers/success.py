"""Reading an env's success signal under the names Gymnasium-style envs use."""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["SUCCESS_KEYS", "read_success"]

#: keys looked up, in order: SB3 / rl-zoo / gymnasium-robotics write ``is_success``, Meta-World ``success``
SUCCESS_KEYS = ("is_success", "success")


def read_success(info: Mapping, success_key: str | None = None) -> bool:
    """The success flag of one step's ``info``.

    :param success_key: the key to read; by default the first of :data:`SUCCESS_KEYS` present.
    :raises ValueError: when the key (or every default key) is missing, naming the fix.
    """
    keys = (success_key,) if success_key is not None else SUCCESS_KEYS
    for key in keys:
        if key in info:
            return bool(info[key])
    raise ValueError(
        f"the env reports no success signal: step info has none of the keys {list(keys)} "
        f"(it has {sorted(info)}). Pass success_key='<your key>' naming the info entry that is true on success."
    )
