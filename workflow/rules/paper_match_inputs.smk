# Inputs of the paper-match rules (workflow/rules/paper_match.smk), the spacecraft against the
# paper's run (docs/training.md, "Which unstated choices make the paper's spacecraft?"):
# config paper_match.enabled (config/sensitivity.yaml turns it on).

PAPER_MATCH = config["paper_match"]
PAPER_MATCH_SYSTEMS = [s for s in ADHDP_SYSTEMS if SETTINGS[s]["model"] == "spacecraft"]
# paper_match.enabled is checked with the config (settings.workflow_config.check_paper_match)


def paper_match_files(kind):
    """The run, evaluation or PCA final indices file of every paper-match system x seed."""
    pattern = {"run": RUN, "evaluation": EVALUATION, "indices": INDICES}[kind]
    return [
        pattern.format(system=s, seed=seed, projection="pca", episode="final")
        for s in PAPER_MATCH_SYSTEMS
        for seed in SEEDS
    ]


def paper_match_outputs():
    """The paper-match table and figure, when enabled."""
    if not PAPER_MATCH["enabled"]:
        return []
    return [
        f"{TABLES}/paper_match.csv",
        f"{TABLES}/paper_match.md",
        f"{TABLES}/paper_match_runs.csv",
        f"{FIGURES}/paper_match.png",
        f"{FIGURES}/paper_match.pdf",
    ]
