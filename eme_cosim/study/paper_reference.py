"""Numbers published in Lv et al. 2021 (Energies 14, 6277, CC BY 4.0), for side-by-side tables.

Everything here is transcribed from the paper's text (``shared/seed``); the figures are not
available, so only values stated in tables or in the text are listed. All values are in the
paper's normalised units.
"""

#: Table 3: (path, alpha) -> output -> (SSE, RMSE, R^2). The paper labels the pressure-ratio
#: output pi_C in Table 3 and EPR elsewhere; we compare it with our EPR.
TABLE3 = {
    ("path12", "n_HC,A_n"): {"n_HC": (0.9508, 0.0103, 0.9979), "n_LC": (0.1539, 0.0041, 0.9996),
                             "EPR": (0.4772, 0.0073, 0.9990)},
    ("pathnew", "n_HC,A_n"): {"n_HC": (0.2701, 0.0035, 0.9994), "n_LC": (0.1623, 0.0042, 0.9996),
                              "EPR": (0.1615, 0.0042, 0.9997)},
    ("path12-noise", "n_HC,A_n"): {"n_HC": (0.9204, 0.0101, 0.9980),
                                   "n_LC": (0.1912, 0.0046, 0.9995),
                                   "EPR": (0.5516, 0.0078, 0.9988)},
    ("path12", "W_f,A_n"): {"n_HC": (0.3830, 0.0065, 0.9992), "n_LC": (0.2505, 0.0053, 0.9994),
                            "EPR": (0.1983, 0.0047, 0.9996)},
}

#: Section 3.2/3.3 and Conclusions: absolute-error range (min, max) of each EM fit on the
#: 100 steady points. ``None`` where the paper gives only the extreme value.
EM_ERROR_RANGES = {
    "n_HC,A_n": {"n_LC": (-0.015, 0.017), "EPR": (-0.022, 0.028), "W_f": (-0.02, 0.024)},
    "W_f,A_n": {"n_HC": (-0.012, None), "n_LC": (-0.006, 0.010), "EPR": (-0.0060, 0.0060)},
}

#: Section 4.2: all eigenvalues of A(alpha) at the 100 steady points have negative real parts
#: (Figures 17-18; the bounds themselves are only in the figures).
EIGENVALUES_ALL_NEGATIVE = {"n_HC,A_n": True, "W_f,A_n": True}

#: Section 3.1: input ranges of the study.
INPUT_RANGES = {"W_f": (1.5906, 2.4060), "A_n": (0.2577, 0.3144)}
