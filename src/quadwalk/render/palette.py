"""The plots' colours of the four legs (one palette for every figure)."""

#: Leg colours: left warm, right cool; fore legs darker than hind legs.
LEG_COLORS = {"LF": "#c0392b", "RF": "#1f5fa8", "LH": "#f39c12", "RH": "#31b5c9"}
