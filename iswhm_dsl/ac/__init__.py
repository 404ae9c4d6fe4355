"""Compilation of a Model to an arithmetic circuit (AC): elimination order, builder, flat circuit, JSON."""
