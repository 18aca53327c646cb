"""Rule train: critic_landscape.agents.training.train, written by write_run."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.agents.training import train, write_run

    timer = Timer()
    ds = train(sm.params.settings, seed=sm.params.seed, system=sm.wildcards.system, progress=False)
    write_run(ds, sm.output.run)
    log.info(
        "trained %s seed %s: %s episodes, diverged=%s, success=%s, %s",
        sm.wildcards.system,
        sm.params.seed,
        ds.attrs.get("episodes_run"),
        ds.attrs.get("diverged"),
        ds.attrs.get("success"),
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
