"""The pipeline's truth job of one run (rule truth, docs/truth.md): the critic against the truth
and the actor's closed loop at the landmark episodes, each batch's truth file and the
closed-loop file written atomically.

The landmark episodes are the diagnosis's: the prospective early episodes and the snapshots. An
early episode the run never reached (it diverged or stopped first), or one whose weights are
not finite, is left out and named in the files' ``episodes_left_out`` attribute: a diverging
run is data, not an error.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape.files.ncfile import read_nc, values_in, write_file
from critic_landscape.files.runs import episode_number


def reached_episodes(run_path: str | Path, asked: Sequence[Any]) -> tuple[list[int], list[str]]:
    """(the asked episodes the run ran with finite actor and critic weights, as numbers; the
    asked ones left out, each with its reason)."""
    run = read_nc(run_path, variables=("episode", "actor_weights", "critic_weights"))
    where = f"run file {run_path}"
    episodes = [int(e) for e in values_in(run, "episode")]
    finite = np.isfinite(values_in(run, "actor_weights")).all(axis=1) & np.isfinite(
        values_in(run, "critic_weights")
    ).all(axis=1)
    ok, left_out = set(), []
    for e in asked:
        ep = episode_number(run, e, where)
        if ep not in episodes:
            left_out.append(f"{e}: not reached (the run ran {len(episodes)} episodes)")
        elif not finite[episodes.index(ep)]:
            left_out.append(f"{e}: weights not finite")
        else:
            ok.add(ep)
    return sorted(ok), left_out


def landmark_truth(
    run_path: str | Path,
    truth_paths: Mapping[str, str | Path],
    closed_loop_path: str | Path,
    episodes: Sequence[Any],
    own_episodes: Sequence[Any],
    records: Sequence[str | Path] = (),
    probe: str | Path | None = None,
    pool_runs: Sequence[str | Path] = (),
    settings: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write the truth file of each batch of ``truth_paths`` (batch -> path: own, probe,
    onpolicy) and the closed-loop file of ``run_path`` at the reached ``episodes`` (the own
    batch at the reached ``own_episodes``, which are recorded). ``settings``: the truth
    config's tol, step_limit, h, pool_size, pool_seed, probe_size, starts, horizon. Returns what was done
    per file."""
    from critic_landscape.closed_loop.closed_loop_file import closed_loop_data_from_run_file
    from critic_landscape.truth.truth_file import truth_data_from_run_file

    settings = dict(settings or {})
    rollout = {k: settings[k] for k in ("tol", "step_limit", "h") if settings.get(k) is not None}
    pool = {k: settings[k] for k in ("pool_size", "pool_seed") if settings.get(k) is not None}
    probe_draw = {
        k: settings[k] for k in ("probe_size", "pool_seed") if settings.get(k) is not None
    }
    # the run is read for its episodes once per episode list, not once per file
    landmarks = reached_episodes(run_path, episodes)
    own = reached_episodes(run_path, own_episodes) if "own" in truth_paths else landmarks
    done: dict[str, Any] = {}
    for batch, path in truth_paths.items():
        chosen, left_out = own if batch == "own" else landmarks
        extra = {
            "own": {"records": records},
            "probe": {"probe": probe, **probe_draw},
            "onpolicy": {"pool_runs": pool_runs, **pool},
        }[batch]
        ds = truth_data_from_run_file(run_path, episode=chosen, batch=batch, **rollout, **extra)
        ds.attrs["episodes_left_out"] = json.dumps(left_out)
        write_file(ds, path, "truth")
        done[batch] = {"episodes": chosen, "left_out": left_out}
    chosen, left_out = landmarks
    loop = {k: settings[k] for k in ("starts", "horizon") if settings.get(k) is not None}
    ds = closed_loop_data_from_run_file(run_path, episode=chosen, **loop)
    ds.attrs["episodes_left_out"] = json.dumps(left_out)
    write_file(ds, closed_loop_path, "closed_loop")
    done["closed_loop"] = {"episodes": chosen, "left_out": left_out}
    return done
