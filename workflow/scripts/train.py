"""Rule train: critic_landscape.adhdp.training.train, written by write_run; an off-policy system
(algorithm: sac, td3, ddpg) critic_landscape.sb3.training.train_offpolicy instead."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.settings.adhdp import is_offpolicy

    timer = Timer()
    if is_offpolicy(sm.params.settings):
        from critic_landscape.sb3.recorder import write_offpolicy_run
        from critic_landscape.sb3.training import train_offpolicy

        ds = train_offpolicy(sm.params.settings, seed=sm.params.seed, system=sm.wildcards.system)
        write_offpolicy_run(ds, sm.output.run)
        log.info(
            "trained %s seed %s (%s): %s episodes, %s steps, evaluation converged=%s failed=%s, %s",
            sm.wildcards.system,
            sm.params.seed,
            ds.attrs["algorithm"],
            ds.attrs["episodes_run"],
            ds.attrs["total_timesteps"],
            ds.attrs["eval_converged"],
            ds.attrs["eval_failed"],
            timer,
        )
        return
    from critic_landscape.adhdp.training import train, write_run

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
