"""benchmarks.redundant: the README's redundant-arm tables from measurements (issue 12)."""

from benchmarks import redundant


def test_sweep_table_means_worst_seed_and_oracle_multiple(tmp_path):
    path = tmp_path / "sweep.csv"
    header = "c1,c2,seed,ga_error_sum_m,ga_dj_sum,ga_fitness_sum,ga_max_error_m,max_error_m,"
    header += "mean_error_m,total_joint_displacement,branch,branch_flips\n"
    rows = ["0.1,0.9,0,0.5,0.02,0,0,1e-6,0,0.12,none,0",
            "0.1,0.9,1,0.3,0.04,0,0,3e-6,0,0.16,none,0",
            "0.9,0.1,0,0.2,1.0,0,0,2e-6,0,1.0,none,0"]
    path.write_text(header + "\n".join(rows) + "\n")
    table = redundant.sweep_table(path, oracle=0.1)
    assert table[2] == "| 0.1 | 0.400 | 0.03 | 3.0e-06 | 0.14 (0.12–0.16) | 1.40 |"
    assert table[3].startswith("| 0.9 | 0.200 | 1 | 2.0e-06 | 1 (1–1) | 10.00 |")


def test_elite_table_groups_seeds():
    rows = [
        {"scenario": "three-link-line", "refinement": "anchored", "ps_starts": 4, "c1": 0.3,
         "seed": s, "max_error_m": e, "total_joint_displacement": d, "oracle_ratio": d / 0.1,
         "run_time_s": 0.1}
        for s, e, d in ((0, 1e-6, 0.12), (1, 4e-6, 0.14))
    ]
    table = redundant.elite_table(rows)
    want = "| three-link-line | anchored | 4 | 0.3 | 0.13 | 1.20–1.40 | 4.0e-06 | 0.100 |"
    assert table[2] == want
