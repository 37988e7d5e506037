"""placeholder"""
from .models import Yang2017ExactSplit


class Yang2017Smooth(Yang2017ExactSplit):
    name = "yang2017_smooth"
    summary = "tbd"
