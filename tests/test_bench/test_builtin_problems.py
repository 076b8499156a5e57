"""Built-in example problems by name: `toppbench list problems`, `solve NAME`, `check NAME`, load_problem(NAME)."""

import json

import pytest

import toppbench
from toppbench.cli import main
from toppbench.problem_file import PROBLEMS_DIR, ProblemError, builtin_problem_names, load_problem


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_the_built_in_problems_are_the_shipped_files():
    assert builtin_problem_names() == sorted(p.stem for p in PROBLEMS_DIR.glob("*.toml"))
    assert {"pendulum", "planar_2r_mvc", "two_link", "ur5_random"} <= set(builtin_problem_names())


def test_list_problems_names_and_describes_each(capsys):
    code, stdout, stderr = run(capsys, "list", "problems")
    assert code == 0 and stderr == ""
    lines = stdout.splitlines()
    assert [line.split()[0] for line in lines] == builtin_problem_names()
    assert all(len(line.split()) > 2 for line in lines)  # a description after the name
    assert len({line.index(line.split()[1]) for line in lines}) == 1  # the descriptions start in one column


def test_load_problem_by_name_is_the_file():
    by_name = load_problem("pendulum")
    by_file = load_problem(PROBLEMS_DIR / "pendulum.toml")
    assert by_name.name == by_file.name == "pendulum"
    assert toppbench.load_problem("two_link").name == "two_link_urdf"  # its URDF found next to the file
    assert toppbench.example_problem("pendulum") == PROBLEMS_DIR / "pendulum.toml"


def test_an_existing_file_wins_over_a_built_in_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "pendulum").write_text('name = "mine"\n[robot]\nname = "point_mass"\n'
                                       '[path]\nwaypoints = [[0.0], [0.5]]\n')
    assert load_problem("pendulum").name == "mine"


@pytest.mark.parametrize("name", ["no_such_problem", "pendulum.toml", "../problems/pendulum", "", "_pendulum"])
def test_neither_a_file_nor_a_built_in_name_is_one_line_naming_the_choices(name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # no such files here
    with pytest.raises(ProblemError, match="built-in problems: pendulum, planar_2r_mvc"):
        load_problem(name)
    for argv in (["solve", name, "--method", "toppra"], ["check", name]):
        code, stdout, stderr = run(capsys, *argv)
        assert code == 2 and stdout == "" and len(stderr.strip().splitlines()) == 1, (argv, stderr)
        assert "built-in problems: " + ", ".join(builtin_problem_names()) in stderr


def test_solve_and_check_a_built_in_problem_by_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # outside the repository's bench/problems
    code, stdout, _ = run(capsys, "check", "pendulum")
    assert code == 0 and json.loads(stdout)["feasible"] is True
    code, stdout, _ = run(capsys, "solve", "pendulum", "--method", "toppra", "--grid", "100")
    record = json.loads(stdout)
    assert code == 0 and record["problem"] == "pendulum" and record["verified"]
