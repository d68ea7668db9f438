"""The selectable estimation methods, by name. Each takes dwells and returns a HeadingResult."""

from companion.domain.enums import Method
from companion.domain.exceptions import MethodInputError
from companion.northfinding.accel_correction import AccelTemperatureModel
from companion.northfinding.heading_result import HeadingResult
from companion.northfinding.kalman_method import G_SENSITIVITY_KEY, estimate_kalman
from companion.northfinding.position_pipeline import PaperPipelineParams

METHOD_NAMES = tuple(m.value for m in Method)


def estimate_heading(
    method: Method | str,
    dwells,
    latitude_deg: float,
    accel_model: AccelTemperatureModel,
    pipeline: PaperPipelineParams = PaperPipelineParams(),
    sensors: dict | None = None,
    bias_epochs_s: tuple[float, ...] = (),
) -> HeadingResult:
    """sensors: the recording's `sensors` metadata; `kalman` reads its gyro g-sensitivity figure there.
    bias_epochs_s: the recording's restarts (Recording.restarts_after_s); `kalman` re-estimates the gyro
    biases after each (the paper's method fits each lap's own bias anyway)."""
    if method == Method.PAPER:
        from companion.northfinding.paper_method import estimate_paper

        return estimate_paper(dwells, latitude_deg, accel_model, pipeline)
    if method == Method.KALMAN:
        g = (sensors or {}).get(G_SENSITIVITY_KEY)
        return estimate_kalman(dwells, latitude_deg, accel_model, None if g is None else float(g), tuple(bias_epochs_s))
    raise MethodInputError(f"unknown method {method!r}; known: {', '.join(METHOD_NAMES)}")
