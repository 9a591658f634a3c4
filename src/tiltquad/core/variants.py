"""The controllers the studies, campaigns and reports name: one table of label, plot colour and scenario section.

A name is a controller kind ('bc', 'smc', 'bstsmc', 'adrc') or a variant of one ('bstsmc-conditioned',
'bstsmc-implicit'); the section is what a scenario's ``[controller]`` holds for it.
"""

#: name -> (label, matplotlib colour, controller section)
VARIANTS = {
    "bc": ("BC", "tab:blue", {"kind": "bc"}),
    "smc": ("SMC", "tab:purple", {"kind": "smc"}),
    "bstsmc": ("BSTSMC", "tab:red", {"kind": "bstsmc"}),
    "bstsmc-conditioned": ("BSTSMC conditioned (explicit)", "tab:green",
                           {"kind": "bstsmc", "anti_windup": "conditioned"}),
    "bstsmc-implicit": ("BSTSMC implicit", "tab:orange", {"kind": "bstsmc", "discretization": "implicit"}),
    "adrc": ("ADRC", "tab:brown", {"kind": "adrc"}),
}


def label(name):
    """The display label of a controller name (the name itself if it is not in the table)."""
    return VARIANTS[name][0] if name in VARIANTS else str(name)


def colour(name):
    """The plot colour of a controller name (grey if it is not in the table)."""
    return VARIANTS[name][1] if name in VARIANTS else "tab:gray"


def section(name):
    """The ``[controller]`` section of a controller name (a copy)."""
    return dict(VARIANTS[name][2])
