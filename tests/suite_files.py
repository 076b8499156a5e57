"""Small suite files for the runner tests (local and Dask)."""

PENDULUM = 'robot = { name = "pendulum" }\npath = { waypoints = [[-1.0], [1.0]] }\n'
SECOND = '[[problems]]\nname = "swing2"\nrobot = { name = "pendulum" }\npath = { waypoints = [[-0.5], [1.2]] }\n'


def write_suite(tmp_path, methods, name="mini", timeout=60, problems=2):
    """A suite of the pendulum swing (and a second swing if ``problems`` is 2) with ``methods``,
    each given as the body of a ``[[methods]]`` table."""
    text = f'name = "{name}"\ntimeout = {timeout}\n[[problems]]\nname = "swing"\n{PENDULUM}'
    if problems == 2:
        text += SECOND
    for method in methods:
        text += f"[[methods]]\n{method}\n"
    file = tmp_path / f"{name}.toml"
    file.write_text(text)
    return file
