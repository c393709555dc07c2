from .engine import ENGINE
