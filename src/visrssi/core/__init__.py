"""What every step shares: the validated config, the settings objects built from it, paths, logs."""
