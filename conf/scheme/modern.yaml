# @package _global_
# generated from sphstudy.schemes.BUNDLES['modern'] by sphstudy.schemes.write_scheme_group(); do not edit
wall: adami
open_boundary: characteristic
density: delta
integrator: kdk
start: ramp
regularisation: shift
beta: 0.0
numerics:
  c_visc: 0.125
  delta_form: antuono
  shift_mean: removed
