# @package _global_
# generated from sphstudy.registry.REGISTRIES['kernel'] by sphstudy.cli.write_conf_groups(); do not edit
# Wendland C2, Wendland 1995, paper Eq. (12)
kernel: wendland
