"""Reports of one experiment: the cells' T90 tables, bands, distributions, platforms."""
