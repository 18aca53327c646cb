"""Rule curvature: critic_landscape.curvature.hessian.curvature_report, written by curvature.curvature_file.write_curvature."""

from _common import Timer, start


def main(sm) -> None:
    log = start(sm)
    from critic_landscape.curvature.curvature_file import write_curvature
    from critic_landscape.curvature.hessian import curvature_report

    timer = Timer()
    report = curvature_report(
        sm.input.run,
        projections=list(sm.params.projections),
        seed=sm.params.seed,
        td_form=sm.params.td_form,
    )
    write_curvature(report, sm.output.curvature)
    log.info(
        "curvature at episode %s: captured fraction %s, %s",
        report["episode"],
        {name: plane["captured_fraction"] for name, plane in report["planes"].items()},
        timer,
    )


main(snakemake)  # noqa: F821 - the object Snakemake's script directive defines
