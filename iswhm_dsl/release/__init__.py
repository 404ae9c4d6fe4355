"""A release: the verified runtime tables, generated C and certificate of a model (``build``), and the
check that a generated release on disk still encodes its spec (``tables_check``, ISW7xx)."""
