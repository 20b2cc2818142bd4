"""Type stubs of the extension module geso._geso (the Rust side; use the geso package)."""

from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

class DesignError(Exception):
    """A valid request the numerics cannot carry out."""

def design(spec_json: str) -> str: ...
def read_design(text: str, toml: bool = False) -> str: ...
def lyap(a: np.ndarray, q: np.ndarray) -> np.ndarray: ...
def dlyap(a: np.ndarray, q: np.ndarray) -> np.ndarray: ...
def place_observer(
    a: np.ndarray, c: np.ndarray, poles: Sequence[Tuple[float, float]]
) -> Tuple[np.ndarray, str, float, float]: ...
def codegen_source(design_json: str, lang: str = "rust", float: str = "f64", name: str = "Observer") -> str: ...
def parse_poles(text: str) -> List[Tuple[float, float]]: ...
def simulate(
    scenario: str = "paper",
    controller: str = "geso",
    observer: str = "discrete",
    order: int = 5,
    bandwidth: float = 300.0,
    sample_time: float = 1e-4,
    duration: Optional[float] = None,
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    initial_pose: Optional[Tuple[float, float, float]] = None,
    observer_start: str = "reference",
) -> Tuple[str, Dict[str, np.ndarray]]: ...
def limits() -> Tuple[int, int]: ...
def analyze(request_json: str, observer_json: str, eps: Optional[float] = None) -> str: ...
def tune(
    request_json: str,
    min_modulus: float,
    eps_range: Sequence[float],
    max_order: int,
    points: int,
    min_bandwidth: Optional[float] = None,
    max_bandwidth: Optional[float] = None,
) -> str: ...
def loop_statespace(
    request_json: str, observer_json: str, eps: Optional[float] = None
) -> Dict[str, object]: ...
def version() -> str: ...
def simulate_plant(
    plant_toml: str,
    trajectory_csv: str,
    design_json: Optional[str] = None,
    controller: str = "geso",
    order: int = 5,
    bandwidth: float = 300.0,
    sample_time: float = 1e-4,
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    wc: Optional[float] = None,
) -> Tuple[str, Dict[str, np.ndarray]]: ...
