"""The thesis's experiments that ``study reproduce`` runs, chapter by chapter: each a figure or
table of the thesis, and the study that reproduces it (``protocols/<name>.toml``).

Names only, so that the ``study`` command lists the chapters and their experiments (``study
--help``) without loading what the pages are made with; :mod:`reports.chapter` makes each
chapter's page from them.
"""

from __future__ import annotations

#: The study of each row of Table 4.2 that the platform runs; a row without one shows the
#: thesis's numbers only.
TABLE_4_2_STUDIES = {
    "Cart-Pole": "ch4-table4-2-cartpole",
    "pendulum": "ch4-table4-2-pendulum",
    "real pendulum": "ch4-table4-2-pendulum-real",
    "wedge": "ch4-table4-2-wedge",
    "real wedge": "ch4-table4-2-wedge-real",
}
#: The symbols of Tables 5.1 (the simulated 3-DoF arm) and 5.2 (the real UR5), in their order.
TABLES_5_SYMBOLS = ("a", "c", "l", "m", "p", "s")
#: The study of each row: its table, and the arm that writes.
TABLES_5_ARMS = {"5.1": "3dof", "5.2": "6dof"}


def letters_study(table: str, symbol: str) -> str:
    figure = "5-6" if table == "5.1" else "5-9"
    return f"ch5-fig{figure}-letters-{TABLES_5_ARMS[table]}-{symbol}"


#: Each chapter's experiments in the thesis's order, by the chapter's number: (figure, study name).
EXPERIMENTS = {
    3: [
        ("3.4a", "ch3-fig3-4a-mountaincar-keyboard"), ("3.4b", "ch3-fig3-4b-mountaincar-gestures"),
        ("3.5a", "ch3-fig3-5a-cartpole-keyboard"), ("3.5b", "ch3-fig3-5b-cartpole-keyboard-5x"),
        ("3.5c", "ch3-fig3-5c-cartpole-gestures"), ("3.6", "ch3-fig3-6-dribbling-1d"),
        ("3.8", "ch3-fig3-8-dribbling-3d"), ("3.11", "ch3-fig3-11-bicycle"),
        ("3.12, 3.13", "ch3-ablation-cartpole"),
    ],
    4: [
        ("4.3", "ch4-fig4-3-cartpole-ps"), ("4.4", "ch4-fig4-4-hybrids-eta0"), ("4.5", "ch4-fig4-5-hybrids-eta20"),
        ("4.6", "ch4-fig4-6-hybrids-eta40"), ("4.7", "ch4-fig4-7-cartpole-people"), ("4.9", "ch4-fig4-9-pendulum"),
        ("4.9, real", "ch4-fig4-9-pendulum-real"), ("4.11", "ch4-fig4-11-arm-ik"),
        *((f"T4.2, {label}", name) for label, name in TABLE_4_2_STUDIES.items()),
    ],
    5: [
        *((f"5.6, {symbol}", letters_study("5.1", symbol)) for symbol in TABLES_5_SYMBOLS),
        *((f"5.9, {symbol}", letters_study("5.2", symbol)) for symbol in TABLES_5_SYMBOLS),
        ("5.11, z to 2", "ch5-fig5-11-reuse-z-2"), ("5.11, V to U", "ch5-fig5-11-reuse-v-u"),
        ("5.13", "ch5-fig5-13-viapoint-1dof"),
        *((f"{figure}, {space} space", f"ch5-fig{figure.replace('.', '-')}-viapoint-{dofs}dof{suffix}")
          for figure, dofs in (("5.15", 2), ("5.16", 10), ("5.17", 50))
          for space, suffix in (("joint", ""), ("Cartesian", "-cartesian"))),
        ("5.19", "ch5-fig5-19-ball-in-cup-demo"), ("5.20", "ch5-fig5-20-ball-in-cup-scratch"),
        ("5.21", "ch5-fig5-21-ball-in-cup-small"),
    ],
}
