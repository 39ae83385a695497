"""Progress of a study where stderr is not a terminal: one line per finished case on
stdout, with the elapsed and the expected time."""

import re

from shoefem.dynamics.ride_run import RideSettings
from shoefem.study.runner import ClusterSettings, expand_grid, run_study
from shoefem.study.cases import RideCase, run_ride_case


def test_one_line_per_finished_case(tmp_path, capsys):
    cases = expand_grid(RideCase(settings=RideSettings(duration_s=0.5)),
                        {"car.shoe_spring_stiffness_n_per_m": [6e4, 8e4, 1.2e5]})
    serial = ClusterSettings(executor="serial")
    run_study(cases[:1], run_ride_case, store=tmp_path, cluster=serial, progress=False)
    assert capsys.readouterr().out == ""          # progress=False: nothing
    run_study(cases, run_ride_case, store=tmp_path, cluster=serial)
    lines = capsys.readouterr().out.splitlines()
    pattern = r"study: (\d)/2 cases computed \(1 reused\), \d+ s elapsed, about \d+ s to go"
    assert [re.fullmatch(pattern, line).group(1) for line in lines] == ["1", "2"], lines
    assert lines[-1].endswith("about 0 s to go")
    run_study(cases, run_ride_case, store=tmp_path, cluster=serial)
    assert capsys.readouterr().out == ""          # nothing to compute: no line
