"""Rule pd: critic_landscape.envs.baseline.pd_run, written by write_pd."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.envs.baseline import pd_run, write_pd

    ds = pd_run(sm.params.settings, duration=sm.params.duration)
    write_pd(ds, sm.output.pd)
    log.info("PD baseline: %d steps, %s s", ds.sizes["time"], sm.params.duration)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
