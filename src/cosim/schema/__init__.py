"""Schemas of every input file (scenario, machine, stand, hydraulics, system, study, a
vendor FMU's port map): one mechanism (:mod:`cosim.schema.core`, JSON Schema through
``jsonschema``), one module per file kind; :mod:`cosim.schema.kinds` tells a file's kind
(``cosim check``: :mod:`cosim.check`), :mod:`cosim.schema.docs` writes the reference pages
in ``docs/``.

Low in the layering: it imports only :mod:`cosim.errors` (and, for the hydraulics, the
FMUs' variable tables), so every loader can use it.
"""
