# @package _global_
# generated from sphstudy.registry.REGISTRIES['eos'] by sphstudy.cli.write_conf_groups(); do not edit
# P = Cs^2 rho, paper Eq. (3)
eos: ideal_gas
