# @package _global_
# generated from sphstudy.registry.REGISTRIES['viscosity'] by sphstudy.cli.write_conf_groups(); do not edit
# Shao and Lo 2003, paper Eq. (7)
viscosity: shao_lo
