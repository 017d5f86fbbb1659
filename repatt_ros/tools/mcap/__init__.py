"""MCAP logs: :mod:`.log` writes them (and reads them back), :mod:`.reading` reads them robustly."""
