"""Rule interactive: critic_landscape.interactive.surface_html for the representative seed."""

from _common import start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.interactive import surface_html
    from critic_landscape.landscape import open_landscape
    from critic_landscape.tables import representative_file

    path = representative_file(
        sm.input.representative, dict(zip(sm.params.seeds, sm.input.landscapes, strict=True))
    )
    with open_landscape(path) as ds:
        surface_html(ds, sm.output.html)
    log.info("interactive surface of %s", path)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
