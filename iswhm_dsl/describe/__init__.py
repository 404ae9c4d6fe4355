"""Human-readable views of a Model: the variable table of ``iswhm show`` and the Graphviz DOT graph."""
