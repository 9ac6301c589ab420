# @package _global_
# generated from sphstudy.registry.REGISTRIES['viscosity'] by sphstudy.cli.write_conf_groups(); do not edit
# Morris et al. 1997, paper Eq. (6)
viscosity: morris
