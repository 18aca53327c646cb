"""Rule interactive: critic_landscape.figures.interactive.surfaces_html of the representative runs."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.analysis.representatives import representative_outcomes
    from critic_landscape.figures.interactive import surfaces_html
    from critic_landscape.files.io import open_file

    # (system, seed) -> outcome, from the representative choices
    outcome_of = representative_outcomes(sm.input.representatives)
    entries = []
    for path in sm.input.landscapes:
        ds = open_file(path, "landscape")  # read into memory, file closed
        system, seed = ds.attrs["system"], int(ds.attrs["seed"])
        outcome = outcome_of[(system, seed)]
        ds.attrs["outcome"] = outcome
        label = f"{ds.attrs['projection']} plane, {ds.attrs['reference_episode_label']} episode"
        entries.append((f"{system}, {outcome} (seed {seed})", label, ds))
        log.info("surface %d: %s", len(entries), path)
    surfaces_html(entries, sm.output.html)
    log.info("%d surfaces in %s", len(entries), sm.output.html)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
