# @package _global_
# generated from sphstudy.registry.REGISTRIES['kernel'] by sphstudy.cli.write_conf_groups(); do not edit
# cubic B-spline, Monaghan 1988, paper Eq. (11)
kernel: cubic
