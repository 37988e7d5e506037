"""The wall-collision theory library: closed forms, exact integrals and comparison walls."""
from .models import WallModel, describe_models, get_model, model_names  # noqa: F401
from .parameters import WallParameters  # noqa: F401
