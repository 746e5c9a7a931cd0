"""Named scenarios of SCENARIOS.md. Each module builds its problem, runs it, and returns
plain numbers and arrays; ``records`` turn results into verification records."""
