"""A results file written before the feasible columns were appended still resumes, aligned."""

import csv
import math

from toppbench.results import COLUMNS, ResultsFile, load_rows

# The 23-column schema of the previous release: every column before the feasible ones.
OLD = list(COLUMNS[: COLUMNS.index("feasible_duration")])


def test_an_old_file_gains_the_new_columns_and_new_rows_line_up(tmp_path):
    file = tmp_path / "results.csv"
    with file.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(OLD)
        writer.writerow(["p", "r", 1, "", "rigid", "m", "100", 0, "ok", "False", 1.5] + [""] * (len(OLD) - 11))
    assert math.isnan(load_rows(file)["feasible_duration"].iloc[0])  # read as empty, not an error
    store = ResultsFile(file)
    assert store.has(("p", "m", "100", 0))
    store.append({"problem": "q", "robot": "r", "method": "m", "grid": "100", "repeat": 0, "status": "ok",
                  "verified": False, "duration": 1.0, "feasible_duration": 1.01, "feasible_message": ""})
    with file.open(newline="") as handle:
        assert next(csv.reader(handle)) == list(COLUMNS)
    rows = load_rows(file)
    assert list(rows["problem"]) == ["p", "q"]
    assert list(rows["duration"]) == [1.5, 1.0]
    assert math.isnan(rows["feasible_duration"].iloc[0]) and rows["feasible_duration"].iloc[1] == 1.01
    assert list(rows["feasible_message"]) == ["", ""]
