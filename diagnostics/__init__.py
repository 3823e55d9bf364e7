"""diagnostics — from a measured vibration record to a fault type and an outer-race spall width."""
