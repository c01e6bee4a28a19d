"""Reports: figures, tables and output files. With ``delta_gym.cli`` the only package that prints
tables or imports matplotlib."""
