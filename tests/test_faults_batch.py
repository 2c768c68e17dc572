"""``capsule simulate --batch``: every input line gives exactly one output line."""

from __future__ import annotations

import json

from capsule.cli import main


def test_a_bad_line_does_not_stop_the_batch(tmp_path, capsys) -> None:
    lines = [
        '{"omega": 1.3, "k": 1}',
        '{"mu": ' + "9" * 400 + ', "k": 1}',  # too large for a float
        '{"beta": 1e999, "k": 1}',  # json reads this as inf
        '{"k": ' + "9" * 400 + "}",  # an integer number of periods no float can hold
        "[" * 100_000,  # nested deeper than the JSON parser's recursion limit
        '{"omega": 1.7, "k": 1}',
    ]
    batch = tmp_path / "cases.jsonl"
    batch.write_text("\n".join(lines) + "\n")
    code = main(["simulate", "--batch", str(batch), "--json"])
    out = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [record["line"] for record in out] == [1, 2, 3, 4, 5, 6]
    assert out[0]["status"] == 0 and out[5]["status"] == 0
    assert out[0]["Xp"] != out[5]["Xp"]  # each line ran with its own parameters
    assert out[1]["status"] == -1 and "line 2" in out[1]["error"] and "mu" in out[1]["error"]
    assert out[2]["status"] == -1 and "beta" in out[2]["error"]
    for number in (4, 5):
        record = out[number - 1]
        assert record["status"] == -1 and record["error"].startswith(f"line {number}: ")
    assert code == 1
