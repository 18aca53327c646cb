"""Rule plot_framework: critic_landscape.framework.figures's figures of one representative run
(actor landscape surfaces and contours, trajectories, state-TD maps), in one job."""

from pathlib import Path

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.framework.figures import actor_landscape_figures, trajectory_figure
    from critic_landscape.framework.state_td_figures import state_td_figure

    # output name (without extension) -> its png and pdf, in that order
    figures = {}
    for path in sorted(sm.output.figures, key=lambda p: Path(p).suffix != ".png"):
        figures.setdefault(Path(path).stem, []).append(path)
    outcome = sm.wildcards.outcome
    pairs = [(p, e) for p in sm.params.projections for e in sm.params.episodes]
    landscapes = dict(zip(pairs, sm.input.actor_landscapes, strict=True))
    trajectories = dict(zip(sm.params.projections, sm.input.trajectories, strict=True))
    for (projection, episode), path in landscapes.items():
        name = f"actor_{projection}_{episode}"
        actor_landscape_figures(
            path,
            surface=figures[f"{name}_surface"],
            contour=figures[f"{name}_contour"],
            episode=episode,
            levels=sm.params.levels,
            dpi=sm.params.dpi,
            outcome=outcome,
        )
        log.info("actor landscape figures of %s", path)
    for projection, path in trajectories.items():
        # the plane's explained variance comes from the actor landscape of the same plane
        trajectory_figure(
            path,
            figures[f"trajectory_{projection}"],
            landscape=landscapes[(projection, sm.params.trajectory_episode)],
            dpi=sm.params.dpi,
            outcome=outcome,
        )
        log.info("trajectory figure of %s", path)
    for episode, path in zip(sm.params.episodes, sm.input.state_td, strict=True):
        state_td_figure(path, figures[f"state_td_{episode}"], dpi=sm.params.dpi, outcome=outcome)
        log.info("state-TD figure of %s", path)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
