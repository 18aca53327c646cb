"""Rule pd: critic_landscape.envs.baseline.pd_run, written by files.ncfile.write_file (kind "pd")."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.envs.baseline import pd_run
    from critic_landscape.files.ncfile import write_file

    ds = pd_run(sm.params.settings, duration=sm.params.duration)
    write_file(ds, sm.output.pd, "pd")
    log.info("PD baseline: %d steps, %s s", ds.sizes["time"], sm.params.duration)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
