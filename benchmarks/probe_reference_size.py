"""What a probe landscape's file weighs with its probe inline and by reference.

    python benchmarks/probe_reference_size.py RUN_FILE... [--config config.yaml]

For each ADHDP run file, the system's probe is made from the config's ``probe`` settings (as
rule probe makes it) in a temporary results tree, and the run's final-episode PCA landscape on
it, with the config's ``comparable`` settings, is written twice: as the comparable job writes it
(``write_comparable``: the probe by reference) and with the batch inline (``write_file``, what
the job wrote before). Prints the probe's samples and both sizes in bytes; the difference times
the probe landscapes of a config (systems x seeds x projections x (snapshots + early episodes))
is what results/ saves.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--config", type=Path, default=Path("config.yaml"))
    args = parser.parse_args()
    from critic_landscape.comparable.landscapes import comparable_landscape_data, write_comparable
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import read_nc, write_file
    from critic_landscape.settings.adhdp import load_yaml, resolve_settings
    from critic_landscape.settings.probe import probe_overrides, probe_settings

    config = load_yaml(args.config)
    c = config["comparable"]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "results"
        for run in args.runs:
            system = str(read_nc(run, variables=[]).attrs["system"])
            settings = resolve_settings(system, config)
            probe = root / "probes" / f"{system}.nc"
            if not probe.exists():
                p = probe_settings(settings["model"], probe_overrides(config, settings["model"]))
                write_file(probe_data(settings, p, system), probe, "probe")
            data = comparable_landscape_data(
                run, "pca", "final", batch="probe", probe=probe, resolution=c["resolution"],
                scale=c["scale"], shared_extent=c["shared_extent"], uncertainty=c["uncertainty"],
                td_form=config["landscape"]["td_form"], margin=config["landscape"]["margin"],
            )  # fmt: skip
            by_reference = write_comparable(data, root / "landscapes_probe" / f"{run.stem}.nc")
            inline = write_file(data, root / f"inline_{run.stem}.nc", "landscape")
            row = {
                "run": str(run),
                "system": system,
                "probe_samples": int(data.attrs.get("n_samples", 0)),
                "inline_bytes": inline.stat().st_size,
                "by_reference_bytes": by_reference.stat().st_size,
            }
            print(json.dumps(row))


if __name__ == "__main__":
    main()
