"""argparse types whose errors name the flag: shared by the neuromod and bridge command lines."""

from __future__ import annotations

import argparse


def _number(flag: str, text: str, kind):
    try:
        return kind(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise argparse.ArgumentTypeError(f"{flag} must be {what}, got {text!r}") from None


def unit_float(flag: str):
    """A float in [0, 1]."""
    def parse(text):
        value = _number(flag, text, float)
        if not 0.0 <= value <= 1.0:
            raise argparse.ArgumentTypeError(f"{flag} must be in [0, 1], got {text}")
        return value
    return parse


def positive(flag: str, kind=int):
    """An int (or float) > 0."""
    def parse(text):
        value = _number(flag, text, kind)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"{flag} must be positive, got {text}")
        return value
    return parse


def non_negative(flag: str):
    """An int >= 0."""
    def parse(text):
        value = _number(flag, text, int)
        if value < 0:
            raise argparse.ArgumentTypeError(f"{flag} must be >= 0, got {value}")
        return value
    return parse
