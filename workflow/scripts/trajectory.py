"""Rule trajectory: critic_landscape.framework.tbw_trajectory.trajectory_data_from_run_file (the run
with the steps of its record files, on the actor landscape's plane), written by write_trajectory."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.framework.tbw_trajectory import (
        trajectory_data_from_run_file,
        write_trajectory,
    )

    timer = Timer()
    data = trajectory_data_from_run_file(
        sm.input.run,
        episode=sm.params.episode,
        projection=sm.wildcards.projection,
        seed=sm.params.seed,
        records=list(sm.input.records),
    )
    write_trajectory(data, sm.output.trajectory)
    log.info("trajectory of %s recorded steps, %s", data.sizes.get("step"), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
