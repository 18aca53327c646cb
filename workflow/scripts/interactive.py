"""Rule interactive: critic_landscape.interactive.surfaces_html of the representative seeds."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.interactive import surfaces_html
    from critic_landscape.landscape import open_landscape
    from critic_landscape.tables import representative_file

    seeds = list(sm.params.seeds)
    representatives = dict(zip(sm.params.systems, sm.input.representatives, strict=True))
    landscapes = list(sm.input.landscapes)
    entries = []
    for k, surface in enumerate(sm.params.surfaces):
        # the rule lists every surface's seeds in a row, in the order of params.surfaces
        files = landscapes[k * len(seeds) : (k + 1) * len(seeds)]
        path = representative_file(
            representatives[surface["system"]], dict(zip(seeds, files, strict=True))
        )
        ds = open_landscape(path)  # read into memory, file closed
        label = f"{surface['projection']} plane, {surface['episode']} episode"
        entries.append((surface["system"], label, ds))
        log.info("surface %d: %s", k + 1, path)
    surfaces_html(entries, sm.output.html)
    log.info("%d surfaces in %s", len(entries), sm.output.html)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
