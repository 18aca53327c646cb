"""Does the TD spectrum warn before divergence? Train (or reuse) seeds of several systems, compute
every run's spectrum at every episode end and write the early-warning table (docs/td_spectrum.md).

    python benchmarks/td_spectrum_validation.py --out /tmp/tdval --seeds 0-9 \
        --system config.yaml:spacecraft_literal --system config.yaml:spacecraft \
        --system config.yaml:cartpole --system config.yaml:cartpole_literal \
        --system config/variants.yaml:spacecraft_literal_target \
        --system config/variants.yaml:spacecraft_td0 \
        --pair spacecraft_literal,spacecraft --pair spacecraft_literal,spacecraft_literal_target

SAC convergent against divergent: an off-policy run has a spectrum at the episodes with a replay
batch, so --snapshot-episodes adds the early ones to what its recorder keeps (recording only:
the training is the same):

    python benchmarks/td_spectrum_validation.py --out /tmp/sacval \
        --system config/offpolicy.yaml:spacecraft_sac:0-5 \
        --system config/offpolicy.yaml:spacecraft_sac_divergent:0-2 \
        --pair spacecraft_sac_divergent,spacecraft_sac --snapshot-episodes 1,2,5,10,20,50,100,150

Runs already in ``OUT/runs/{system}/seed{seed}.nc`` are reused; the spectra go to
``OUT/td_spectrum/{system}/seed{seed}.nc``, the tables to ``OUT/td_spectrum.{csv,md}`` (the
warning) and ``OUT/td_spectrum_episodes.{csv,md}``; the CPU seconds of each spectrum are printed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import yaml


def seeds_of(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seeds", default="0-9")
    p.add_argument(
        "--system",
        action="append",
        default=[],
        help="CONFIG:SYSTEM[:SEEDS] (SEEDS: its own --seeds)",
    )
    p.add_argument("--pair", action="append", default=[], help="UNSTABLE,STABLE")
    p.add_argument(
        "--snapshot-episodes",
        default="",
        help="episodes (e.g. 1,5,10) whose replay batch an off-policy run keeps besides mid and final",
    )
    p.add_argument("--probe-dir", type=Path, default=None, help="probe files {system}.nc")
    p.add_argument("--reuse", action="store_true", help="keep spectrum files already made")
    p.add_argument(
        "--early-records",
        default="",
        help="episodes (e.g. 1-5) to record by replay; their spectra on their own steps go to "
        "OUT/td_spectrum_own and the warning table from them to OUT/td_spectrum_own.{csv,md}",
    )
    args = p.parse_args()

    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.settings.adhdp import is_offpolicy, resolve_settings
    from critic_landscape.td_spectrum.spectrum import td_spectrum_data_from_run_file
    from critic_landscape.td_spectrum.warning import write_td_warning

    base = yaml.safe_load(Path("config.yaml").read_text())
    spectra, own = [], []
    for item in args.system:
        config_path, system, *own_seeds = item.split(":")
        cfg = yaml.safe_load(Path(config_path).read_text())
        cfg = {**base, "systems": cfg["systems"]}
        for seed in seeds_of(own_seeds[0] if own_seeds else args.seeds):
            run = args.out / "runs" / system / f"seed{seed}.nc"
            if not run.exists():
                settings = resolve_settings(system, cfg, {})
                if is_offpolicy(settings):
                    if args.snapshot_episodes:
                        settings = {
                            **settings,
                            "snapshot_episodes": seeds_of(args.snapshot_episodes),
                        }
                    # SAC/TD3/DDPG: the pipeline's own trainer and evaluation (rule train)
                    from critic_landscape.files.offpolicy_run import write_offpolicy_run
                    from critic_landscape.sb3.training import train_offpolicy

                    write_offpolicy_run(train_offpolicy(settings, seed=seed, system=system), run)
                else:
                    write_run(train(settings, seed=seed, system=system, progress=False), run)
            out = args.out / "td_spectrum" / system / f"seed{seed}.nc"
            probe = None
            if args.probe_dir is not None:
                probe = args.probe_dir / f"{system}.nc"
            if not (args.reuse and out.exists()):
                t0 = time.process_time()
                data = td_spectrum_data_from_run_file(run, episode="all", probe=probe)
                write_file(data, out, "td_spectrum")
                cpu = time.process_time() - t0
                n = data.sizes["episode"]
                print(f"{system} seed {seed}: {n} episode ends, {cpu:.2f} s CPU", flush=True)
            spectra.append(out)
            if args.early_records:
                own.append(early_spectrum(args, cfg, system, seed, run))
    pairs = [pair.split(",") for pair in args.pair]
    write_td_warning(
        spectra, args.out / "td_spectrum.csv", args.out / "td_spectrum_episodes.csv", pairs
    )
    print((args.out / "td_spectrum.md").read_text())
    if own:
        write_td_warning(
            own, args.out / "td_spectrum_own.csv", args.out / "td_spectrum_own_episodes.csv", pairs
        )
        print((args.out / "td_spectrum_own.md").read_text())


def early_spectrum(args, cfg, system: str, seed: int, run: Path) -> Path:
    """The spectrum at the early episodes, each on its own steps (recorded by replaying the
    training): no data from after the episode enters its spectrum."""
    from critic_landscape.adhdp.training import record_episodes, write_records
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.files.runs import open_run
    from critic_landscape.settings.adhdp import resolve_settings
    from critic_landscape.td_spectrum.spectrum import td_spectrum_data_from_run_file

    records = args.out / "records" / system / f"seed{seed}.nc"
    out = args.out / "td_spectrum_own" / system / f"seed{seed}.nc"
    if args.reuse and out.exists():
        return out
    if not records.exists():
        settings = resolve_settings(system, cfg, {})
        with open_run(run) as ds:
            rec = record_episodes(settings, seed, seeds_of(args.early_records), ds)
        write_records(rec, records)
    data = td_spectrum_data_from_run_file(run, episode="recorded", records=[records])
    write_file(data, out, "td_spectrum")
    return out


if __name__ == "__main__":
    main()
