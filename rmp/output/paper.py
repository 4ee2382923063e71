"""What the paper reports, in one place: the gains its sweeps returned (Section V) and the
share of time in which its preconditioned law had the lower position error."""

# (experiment, law) -> (k_R, k_q, k_v, k_Omega), Sections V-A and V-B
PAPER_GAINS = {
    ("exact", "euclidean"): (5.75, 5.75, 7.525, 2.575),
    ("exact", "preconditioned"): (5.75, 5.75, 5.05, 5.05),
    ("inexact", "euclidean"): (15.25, 5.75, 7.525, 5.05),
    ("inexact", "preconditioned"): (20.0, 5.75, 10.0, 7.525),
}
PAPER_FRACTION = {
    "exact": "about 2/3 (higher during the first third)",
    "inexact": "about 75 %, the Euclidean law better along the second corridor",
}
PAPER_SHARES = {"exact": (2 / 3, "about 2/3"), "inexact": (0.75, "about 75 %")}  # the same, as numbers
