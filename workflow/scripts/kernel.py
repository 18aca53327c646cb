"""Rule kernel: critic_landscape.adhdp.training.warm_kernel, the training kernel of one
network shape compiled into numba's cache before the training jobs of that shape."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.adhdp.training import warm_kernel
    from critic_landscape.files.io import write_json
    from critic_landscape.settings.adhdp import resolve_settings

    timer = Timer()
    # the model's defaults with the shape's settings: the same compiled kernel as its runs'
    shape = dict(sm.params.settings)
    settings = resolve_settings("kernel", {"systems": {"kernel": shape}})
    info = warm_kernel(settings)
    write_json({"shape": sm.wildcards.shape, **info}, sm.output.kernel)
    log.info("kernel %s ready, %s", sm.wildcards.shape, timer)


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
