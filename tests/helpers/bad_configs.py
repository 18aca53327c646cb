"""Bad workflow configs and the words Snakemake's refusal of each must hold: {case: (config.yaml,
messages)} (tests/test_workflow_checks.py runs Snakemake on each, tests/test_workflow_config.py
the schema and the plan's checks in process)."""

BAD_CONFIGS = {
    "forecast_training_seed_not_trained": (
        {"forecast": {"training_seeds": [0, 42]}},
        ["forecast.training_seeds", "[42] are not among the config's seeds"],
    ),
    "forecast_every_seed_training": (
        {"forecast": {"training_seeds": list(range(10))}},
        ["forecast.training_seeds", "no seed is left to evaluate on"],
    ),
    "diagnosis_without_own_batch": (
        {"diagnosis": {"batches": ["probe"]}},
        ["diagnosis.batches", "must hold own"],
    ),
    "settings_sweep_even_resolution": (
        {"diagnosis": {"settings_sweep": {"grid": {"resolution": [31, 40]}}}},
        ["diagnosis.settings_sweep.grid", "odd integer"],
    ),
    "settings_sweep_old_key": (
        {"diagnosis": {"sensitivity": {"enabled": True}}},
        ["config.yaml: diagnosis.sensitivity: renamed diagnosis.settings_sweep"],
    ),
    "settings_sweep_batch_not_diagnosed": (
        {"diagnosis": {"settings_sweep": {"batch": "probe"}}},
        ["diagnosis.settings_sweep.batch", "not among diagnosis.batches"],
    ),
    "seed_not_integer": ({"seeds": [0, "one"]}, ["'one' is not of type 'integer'", "seeds"]),
    "seed_negative": ({"seeds": [-1]}, ["-1 is less than the minimum of 0", "seeds"]),
    "unknown_projection": (
        {"projections": {"pca": {}, "tsne": {}}},
        ["'tsne' was unexpected", "projections"],
    ),
    "even_resolution": ({"landscape": {"resolution": 50}}, ["resolution", "odd"]),
    "evolution_every_zero": (
        {"evolution": {"every": 0}},
        ["every", "less than the minimum of 1"],
    ),
    "evolution_hessian_plane": (
        {"evolution": {"projection": "hessian"}},
        ["projection", "evolution"],
    ),
    "negative_resolution": (
        {"landscape": {"resolution": -3}},
        ["resolution", "less than the minimum of 3"],
    ),
    "system_without_model": (
        {"systems": {"cartpole_fast": {"episodes": 5}}},
        ["'model' is a required property", "cartpole_fast"],
    ),
    "unknown_system_setting": (
        {"systems": {"cartpole": {"model": "cartpole", "episodez": 5}}},
        ["systems.cartpole", "episodez"],
    ),
    "bad_system_setting_value": (
        {"systems": {"cartpole": {"model": "cartpole", "episodes": 0}}},
        ["systems.cartpole", "episodes"],
    ),
    "unknown_top_level_key": ({"seed": [0]}, ["'seed' was unexpected"]),
    "table_projection_not_computed": (
        {"projections": {"random": {"seed": 0}}},
        ["tables.projection", "'pca' is not among projections"],
    ),
    "pd_system_not_spacecraft": (
        {"systems": {"cartpole": {"model": "cartpole"}}},
        ["pd.system", "'spacecraft' is not among systems"],
    ),
    # YAML's .nan and .inf pass the schema's bounds; the workflow refuses them by name
    "margin_nan": (
        {"landscape": {"margin": float("nan")}},
        ["landscape.margin", "nan is not a finite number"],
    ),
    "margin_inf": (
        {"landscape": {"margin": float("inf")}},
        ["landscape.margin", "inf is not a finite number"],
    ),
    "pd_duration_inf": (
        {"pd": {"duration": float("inf")}},
        ["pd.duration", "inf is not a finite number"],
    ),
    "indices_nan": (
        {"indices": {"epsilon": float("nan"), "rho": float("inf")}},
        ["indices.epsilon", "nan is not a finite number", "also indices.rho"],
    ),
    "framework_hessian_plane": (
        {"framework": {"projections": ["pca", "hessian"]}},
        ["'hessian' is not one of ['pca', 'random', 'filter']", "['framework']['projections']"],
    ),
    "framework_one_bin": ({"framework": {"bins": 1}}, ["bins", "less than the minimum of 2"]),
    "framework_u_c_nan": (
        {"framework": {"u_c": float("nan")}},
        ["framework.u_c", "nan is not a finite number"],
    ),
    "paper_match_without_spacecraft": (
        {
            "systems": {"cartpole": {"model": "cartpole"}},
            "pd": {"system": None},
            "paper_match": {"enabled": True},
        },
        ["paper_match.enabled", "no ADHDP spacecraft system"],
    ),  # fmt: skip
    "system_setting_nan": (
        {"systems": {"spacecraft": {"model": "spacecraft", "lr_critic": float("nan")}}},
        ["systems.spacecraft.lr_critic", "nan is not a finite number"],
    ),
}
