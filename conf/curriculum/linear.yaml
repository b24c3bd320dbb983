# @package curriculum
name: linear
start: 0.16
end: 0.72
steps: 2000000
