"""Tests of capture file readers, writers and input validation."""
