"""The paper's published numbers (docs/model.md, Sec. IV), for side-by-side comparison."""

#: Table III: RMS of each e1 component, per controller and window (s).
TABLE_III = {
    "bc": {
        "2.5-12.5": [1.223e-2, 1.587e-2, 3.734e-3, 8.935e-3, 1.454e-3, 1.335e-2, 3.041e-2, 1.566e-2],
        "12.5-22.5": [1.081e-2, 1.232e-2, 1.374e-3, 2.990e-3, 9.102e-4, 1.030e-2, 9.864e-3, 3.680e-3],
    },
    "bstsmc": {
        "2.5-12.5": [2.366e-3, 4.272e-3, 1.351e-3, 7.163e-4, 3.346e-4, 3.314e-3, 1.168e-3, 5.867e-4],
        "12.5-22.5": [2.441e-3, 2.638e-3, 1.419e-4, 4.592e-4, 1.956e-4, 2.199e-3, 3.435e-4, 2.190e-4],
    },
}

#: Sec. IV-A: position settling time (s), read from Fig. 2 by the authors ("about").
SETTLING_TIME_POSITION = {"bc": 2.3, "bstsmc": 1.7}
