"""The named episode-seed sets of the task planner's evaluation protocol, in one place.

- ``validation``: seeds 4000-4099 — choosing setups, hyper-parameters and checkpoints;
- ``test``: seeds 5000-5199 — the held-out claims (never used to train or choose anything);
- ``train``: what training episodes use: env i's first episode has seed ``--seed + i``
  (SB3's ``make_vec_env``; ``TrainConfig`` refuses one in the sets above), every later one a
  seed drawn >= :data:`TRAIN_SEED_START` (``HrcEnv.reset()`` without a seed), so no training
  episode replays a validation or test episode.
"""

from __future__ import annotations

TRAIN_SEED_START = 10_000
SEED_SETS: dict[str, range] = {
    "validation": range(4000, 4100),
    "test": range(5000, 5200),
}


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"test"``, ``"test:30"`` (its first 30), ``"validation"``, ``"5000-5099"``
    (inclusive) or ``"3,7,9"``; ValueError otherwise."""
    text = text.strip()
    name, _, count = text.partition(":")
    if name in SEED_SETS:
        seeds = list(SEED_SETS[name])
        if count:
            if not count.isdigit() or not 0 < int(count) <= len(seeds):
                raise ValueError(f"{text!r}: the count must be 1..{len(seeds)}")
            seeds = seeds[:int(count)]
        return seeds
    try:
        if "-" in text:
            low, high = (int(v) for v in text.split("-"))
            if high < low:
                raise ValueError
            return list(range(low, high + 1))
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"seeds must be a set name ({', '.join(SEED_SETS)}[:N]), a range "
                         f"A-B or a list a,b,c; got {text!r}") from None
