# @package grad_stop
# The head is a pure probe: the prediction loss never reaches the encoder.
name: always
