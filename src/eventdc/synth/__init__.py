"""Scene generation. ``toy`` is the minimal moving-object scene behind ``eventdc demo``."""
