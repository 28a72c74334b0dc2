"""The default Rerun layout of a run: the map beside score, police α and the text logs.

Entity-path filters in 0.41 take ``/**`` only as a suffix (no ``*`` inside a path), so the
police targets are listed one by one.
"""

from __future__ import annotations

import rerun.blueprint as rrb

SCORE_PLOTS = (
    ("Score", ("score/legacy", "score/rsl21")),
    ("Humans alive", ("score/humans_alive", "score/civilians_alive")),
    ("Ratios", ("score/hp_ratio", "score/building_ratio")),
    ("Buildings and roads", ("score/burning", "score/burnt", "score/blocked_roads")),
)


MAP_BACKGROUND = (226, 229, 222)
#: simulated seconds per wall second when playing: 5 cycles of 60 s per second
PLAYBACK_SPEED = 300.0


def make_blueprint(
    n_police: int,
    extent: tuple[float, float, float, float] | None = None,
    horizon: float | None = None,
    play_state: str = "following",
) -> rrb.Blueprint:
    """The layout for a run with ``n_police`` police.

    ``extent`` = (x_min, x_max, y_min, y_max) of the map as the view shows it; ``horizon`` the
    run's simulated seconds, which the plots show whole (else they zoom on the time cursor). ``play_state``
    "following" opens a finished recording at its last cycle (and tracks a file still being
    written); "paused" opens it at the start.
    """
    map_contents = ["+ /city/**", "+ /agents/**", *(f"+ /police/{i}/target" for i in range(n_police))]
    bounds = rrb.VisualBounds2D(x_range=extent[:2], y_range=extent[2:]) if extent is not None else None
    map_view = rrb.Spatial2DView(
        name="City",
        origin="/",
        contents=map_contents,
        background=MAP_BACKGROUND,
        visual_bounds=bounds,
    )
    axis = None
    if horizon is not None:
        whole = rrb.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0), end=rrb.TimeRangeBoundary.absolute(seconds=horizon)
        )
        axis = rrb.TimeAxis(view_range=whole)
    score = rrb.Tabs(
        *(
            rrb.TimeSeriesView(name=name, origin="/score", contents=[f"+ /{p}" for p in paths], axis_x=axis)
            for name, paths in SCORE_PLOTS
        ),
        name="Score",
    )
    alpha_views = [
        rrb.TimeSeriesView(name=f"α PF {i}", origin=f"/police/{i}/alpha", contents="$origin/**", axis_x=axis)
        for i in range(n_police)
    ]
    alpha = rrb.Tabs(*alpha_views, name="Police α") if alpha_views else rrb.TextDocumentView(name="no police")
    logs = rrb.Tabs(
        rrb.TextLogView(name="Events", origin="/log"),
        rrb.TextLogView(name="Decisions", origin="/decisions"),
        name="Logs",
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            map_view,
            rrb.Vertical(score, alpha, logs, row_shares=[1.0, 1.0, 0.8]),
            column_shares=[1.6, 1.0],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline="sim_time", playback_speed=PLAYBACK_SPEED, play_state=play_state),
        auto_views=False,
    )
