# @package curriculum
name: constant
p: 0.5
