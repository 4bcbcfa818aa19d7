"""InterFuserDVS reimplementation: world -> sensors -> model -> perception -> safety controller -> control."""

__version__ = "0.1.0"
