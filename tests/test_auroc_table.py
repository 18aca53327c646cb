"""The one schema and writer of the AUROC tables (critic_landscape.diagnosis.auroc_table)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from critic_landscape import CriticLandscapeError
from critic_landscape.diagnosis.auroc_table import (
    AUROC_TABLES,
    STATISTICS,
    auroc_markdown,
    auroc_schema,
    read_auroc_table,
    with_holm,
    write_auroc_table,
)
from critic_landscape.diagnosis.separation import auroc_test

FAST = {"n_resamples": 200, "n_permutations": 200}
TYPES = {str, int, float, bool}


def test_every_table_draws_its_statistics_from_the_one_list():
    for kind, schema in AUROC_TABLES.items():
        names = schema.names
        assert len(set(names)) == len(names), kind
        assert {t for _, t in schema.columns} <= TYPES, kind
        # one permutation p per table, under the name its file has always had
        assert ("p" in names) != ("p_value" in names), kind
        for name, kind_of in schema.columns:
            source = "p_value" if name == schema.p else name
            if source in STATISTICS:
                assert kind_of is STATISTICS[source], (kind, name)
    assert AUROC_TABLES["separation"].p == "p_value"
    assert AUROC_TABLES["diagnosis"].p == AUROC_TABLES["settings_sweep"].p == "p"
    # every key of the test's dict is a declared statistic (Holm's two columns are the table's)
    test = auroc_test([3.0, 4.0, 5.0], [1.0, 2.0, 2.5], **FAST)
    assert set(test) == set(STATISTICS) - {"p_holm", "family_size"}


def _table(kind: str) -> pd.DataFrame:
    schema = auroc_schema(kind)
    test = auroc_test([3.0, 4.0, 5.0], [1.0, 2.0, 2.5], **FAST)
    untested = auroc_test([1.0, 2.0], [], **FAST)
    keys = {"system": "cartpole", "projection": "pca", "episode": "5", "index": "sharpness"}
    rows = [{**keys, **schema.statistics(t)} for t in (test, untested)]
    return with_holm(pd.DataFrame(rows), schema.p)[list(schema.names)]


def test_the_writer_and_reader_keep_columns_types_and_text(tmp_path):
    table = _table("separation")
    path = write_auroc_table(table, tmp_path / "auroc.csv", "separation")
    back = read_auroc_table(path, "separation")
    assert tuple(back.columns) == AUROC_TABLES["separation"].names
    # text stays text ("5" is an episode, not a number); a missing reason reads as ""
    assert back["episode"].tolist() == ["5", "5"] and back["reason"].iloc[0] == ""
    for name, kind in AUROC_TABLES["separation"].columns:
        if kind is int:
            assert pd.api.types.is_integer_dtype(back[name]), name
        elif kind is float:
            assert pd.api.types.is_float_dtype(back[name]), name
    # the untested row's statistics are missing, not zero
    assert np.isnan(back["p_value"].iloc[1]) and back["family_size"].iloc[0] == 1
    with pytest.raises(CriticLandscapeError, match="are not"):
        write_auroc_table(table.drop(columns="note"), tmp_path / "x.csv", "separation")
    with pytest.raises(CriticLandscapeError, match="lacks column"):
        read_auroc_table(path, "diagnosis")
    with pytest.raises(CriticLandscapeError, match="not found"):
        read_auroc_table(tmp_path / "none.csv", "separation")
    with pytest.raises(CriticLandscapeError, match="unknown AUROC table 'auroc'"):
        auroc_schema("auroc")


def test_markdown_lists_tested_rows_and_counts_the_untested():
    lines = auroc_markdown(_table("separation"), "separation").splitlines()
    assert "all 1 tests in this table" in lines[0]
    assert lines[2] == (
        "| system | projection | episode | index | converged | failed | AUROC | interval | p "
        "| p_holm |"
    )
    assert lines[4].startswith("| cartpole | pca | 5 | sharpness | 3 | 3 | 1.000 | [")
    assert lines[-1] == (
        "| cartpole | 1 | only one outcome (2 converged, 0 failed): no test possible |"
    )
    with pytest.raises(CriticLandscapeError, match="settings-sweep table has no Markdown"):
        auroc_markdown(_table("separation"), "settings_sweep")
