"""The protocol's screen (docs/forecast_protocol.md section 1) on hand-made evaluation records."""

from __future__ import annotations

import json

from critic_landscape.analysis.screen import main, screen_table


def records(system, diverged, failed, n=20):
    return [
        {"system": system, "seed": 1000 + i, "diverged": i < diverged, "failed": i < failed}
        for i in range(n)
    ]


def test_a_configuration_enters_only_when_its_rarer_outcome_has_4_of_20():
    table = screen_table(
        records("mixed", 4, 4) + records("all_diverge", 20, 20) + records("fails", 0, 17)
    ).set_index("system")
    assert table.loc["mixed", "verdict"] == "enters the study: diverged and failed mixes"
    assert table.loc["all_diverge", "verdict"] == "not studied: outcomes do not mix (0 of 20)"
    # 3 of 20 converged: the rarer outcome is below 4
    assert table.loc["fails", "verdict"] == "not studied: outcomes do not mix (3 of 20)"
    assert table.loc["fails", "failed"] == 17
    assert table.loc["mixed", "seeds"] == "1000-1019"


def test_the_command_reads_the_evaluation_folder(tmp_path, capsys):
    for r in records("variant", 0, 10):
        folder = tmp_path / r["system"]
        folder.mkdir(exist_ok=True)
        (folder / f"seed{r['seed']}.json").write_text(json.dumps(r))
    main([str(tmp_path)])
    out = capsys.readouterr().out
    (row,) = [line for line in out.splitlines() if "variant" in line]
    assert "1000-1019" in row and "enters the study: failed mixes" in row
