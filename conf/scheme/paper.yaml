# @package _global_
# generated from sphstudy.schemes.BUNDLES['paper'] by sphstudy.schemes.write_scheme_group(); do not edit
wall: paper
open_boundary: paper
density: paper
integrator: paper
start: impulsive
regularisation: none
beta: 0.07
