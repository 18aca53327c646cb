# critic-landscape: critic match loss landscapes of online ADHDP (Liu, Guo, Gill 2026).
# `snakemake -j2 all` trains every system x seed, evaluates the final policies, builds the
# landscapes and their indices, chooses a representative run per system and outcome (converged,
# failed), and writes the tables and figures; docs/pipeline.md explains.
import copy

from snakemake.exceptions import WorkflowError
from snakemake.utils import min_version, validate

from critic_landscape.settings.workflow_config import ConfigKeyError, check_renamed_keys

min_version("9.0")


configfile: "config.yaml"


# Snakemake merges a --configfile into config.yaml key by key, so the systems of config.yaml
# would run too; a command-line config that names systems replaces them instead (e.g.
# config/power.yaml, which runs the cart-pole systems only), and one that names projections
# replaces those (config/sensitivity.yaml: PCA only). Other keys merge as usual.
_overrides = workflow.config_settings.overwrite_config
for _key in ("systems", "projections"):
    if _key in _overrides:
        config[_key] = copy.deepcopy(_overrides[_key])


# a renamed key is refused by its new name before the schema would call it unexpected
try:
    check_renamed_keys(config)
except ConfigKeyError as _exc:
    raise WorkflowError(f"config.yaml: {_exc.key}: {_exc.reason}") from None
validate(config, "workflow/schemas/config.schema.yaml")


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/train.smk"
include: "workflow/rules/landscape.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/plots.smk"
include: "workflow/rules/framework.smk"
include: "workflow/rules/comparison.smk"
include: "workflow/rules/td_spectrum.smk"
include: "workflow/rules/comparable.smk"
include: "workflow/rules/diagnosis.smk"
include: "workflow/rules/paper_match.smk"
include: "workflow/rules/truth.smk"
include: "workflow/rules/forecast.smk"
include: "workflow/rules/explain.smk"


# sweep mode: a job per non-representative run (docs/pipeline.md, "Sweep mode")
if PLAN.sweep_bundle:

    include: "workflow/rules/bundle.smk"


rule all:
    default_target: True
    input:
        # every system's representative choice at once (sweep mode asks for the rest after it)
        PLAN.representative_files(),
        after_choice(PLAN.final_outputs()),
        PLAN.paper_match_outputs(),
        # figures and evolution of the representative run of each outcome that has runs
        chosen(PLAN.representative_outputs),
        # the stability spectrum of every run's critic update (docs/td_spectrum.md)
        after_choice(PLAN.td_spectrum_files()),
        chosen(PLAN.td_spectrum_figures),
        # the critic against the truth of every representative ADHDP run (docs/truth.md)
        chosen(PLAN.truth_figures),
        # the landmark study on the config's own seeds (docs/forecast_protocol.md)
        PLAN.forecast_files(),
        # each representative run explained as a page (critic-landscape explain)
        chosen(PLAN.explain_pages),
