# @package _global_
# generated from sphstudy.registry.REGISTRIES['viscosity'] by sphstudy.cli.write_conf_groups(); do not edit
# paper Eq. (9) with v_ba (sign misprint fixed)
viscosity: incompressible
