"""Rule trajectory: critic_landscape.framework.tbw_trajectory.trajectory_data_from_run_file (the run
with the steps of its record files, on the actor landscape's plane), written by files.ncfile.write_file (kind "trajectory")."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.framework.tbw_trajectory import trajectory_data_from_run_file

    timer = Timer()
    data = trajectory_data_from_run_file(
        sm.input.run,
        episode=sm.params.episode,
        projection=sm.wildcards.projection,
        seed=sm.params.seed,
        records=list(sm.input.records),
    )
    write_file(data, sm.output.trajectory, "trajectory")
    log.info("trajectory of %s recorded steps, %s", data.sizes.get("step"), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
