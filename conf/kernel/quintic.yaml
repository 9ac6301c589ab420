# @package _global_
# generated from sphstudy.registry.REGISTRIES['kernel'] by sphstudy.cli.write_conf_groups(); do not edit
# quintic spline, Schoenberg 1946 / Morris et al. 1997, paper Eq. (13), support 3h
kernel: quintic
