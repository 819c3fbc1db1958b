"""The tests' throwaway PostgreSQL server: puckapp.store.pgtemp (shared with `puckapp bench`)."""

from puckapp.store.pgtemp import PgServer, find_bin, free_port

__all__ = ["PgServer", "find_bin", "free_port"]
