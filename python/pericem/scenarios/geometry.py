"""The bodies of the scenarios (SCENARIOS.md) [cm].

The lengths that the deck's checks (``deck``), the resource estimates (``resources``) and
the provenance records read as well as the scenario modules themselves. They live here,
importing nothing, so that those lower-level modules need not import the scenarios, which
import them.
"""

#: C: the attacked column, width x height
COLUMN_WIDTH, COLUMN_HEIGHT = 4.0, 24.0
#: A2: the tension specimen, width x height
TENSION_WIDTH, TENSION_HEIGHT = 4.0, 8.0
#: A3: the beam, length x height
BEAM_LENGTH, BEAM_HEIGHT = 80.0, 10.0
#: A6: the shrinkage cylinder's outer radius
CYLINDER_R_OUT = 8.0
