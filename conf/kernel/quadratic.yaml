# @package _global_
# generated from sphstudy.registry.REGISTRIES['kernel'] by sphstudy.cli.write_conf_groups(); do not edit
# Johnson et al. 1996, paper Eq. (10); constant second derivative
kernel: quadratic
