# @package _global_
# generated from sphstudy.registry.REGISTRIES['eos'] by sphstudy.cli.write_conf_groups(); do not edit
# P = P0 + Cs^2 (rho - rho0), P0 = beta Cs^2 rho0, paper Eq. (5)
eos: background
