"""Grounded STRIPS/ADL tasks: formulas, the writer, the reader, Fast Downward's SAS output."""
