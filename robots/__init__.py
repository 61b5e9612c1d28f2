"""Robot descriptions shipped with pinocal (installed as ``pinocal.robots``)."""
