# @package _global_
# generated from sphstudy.registry.REGISTRIES['viscosity'] by sphstudy.cli.write_conf_groups(); do not edit
# Takeda et al. 1994, paper Eq. (8) with v_ba (sign misprint fixed)
viscosity: takeda
