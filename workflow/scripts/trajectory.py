"""Rule trajectory: critic_landscape.landscape.trajectory.trajectory_data of a run (with the
steps of its record files) on the plane of its actor landscape, written by write_trajectory."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.landscape.trajectory import (
        trajectory_data_from_files,
        write_trajectory,
    )

    timer = Timer()
    data = trajectory_data_from_files(
        sm.input.run, sm.input.actor_landscape, records=list(sm.input.records)
    )
    write_trajectory(data, sm.output.trajectory)
    log.info("trajectory of %s steps, %s", data.sizes.get("step"), timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
