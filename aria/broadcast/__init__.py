"""Outputs that let other stages show our singers (VMC over OSC)."""
