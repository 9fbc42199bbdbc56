"""Drum and sieve kinematics: gravity, Froude numbers, shaking frequency."""

from __future__ import annotations

import numpy as np

GRAVITY = 9.81  # m/s^2: the decks' `fix gravity` and every formula below


def drum_froude(diameter, rpm, g=GRAVITY):
    """Fr = D omega^2 / (2 g) (the study's definition)."""
    omega = 2.0 * np.pi * np.asarray(rpm) / 60.0
    return np.asarray(diameter) * omega**2 / (2.0 * g)


def sieve_froude(amplitude, frequency, g=GRAVITY):
    """Fr_s = A omega^2 / g with omega = 2 pi frequency."""
    return np.asarray(amplitude) * (2.0 * np.pi * np.asarray(frequency)) ** 2 / g


def sieve_angular_frequency(froude, amplitude, g=GRAVITY):
    """omega = sqrt(Fr_s g / A): the shaking that gives sieving Froude number Fr_s at amplitude A."""
    return np.sqrt(np.asarray(froude) * g / np.asarray(amplitude))
