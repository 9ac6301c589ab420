# @package _global_
# generated from sphstudy.registry.REGISTRIES['eos'] by sphstudy.cli.write_conf_groups(); do not edit
# P = Cs^2 (rho - rho0), paper Eq. (4)
eos: linear
