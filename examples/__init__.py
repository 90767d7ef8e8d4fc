"""Examples of twostage: notebooks and a controller of your own (``my_controller``)."""
