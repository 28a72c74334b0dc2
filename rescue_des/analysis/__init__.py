"""Read an MCAP recording back into tables, summarise it, plot it.

The notebook API::

    from rescue_des import analysis
    rec = analysis.load("recordings/virtual_city-1.mcap")
    rec.decisions.to_pandas()          # one pyarrow Table per channel (pandas only if installed)
    rec.events_of("RoadCleared")       # one event kind, only its own columns
    analysis.summarize(rec)            # the dict ``rescue-des analyze --json`` prints
    analysis.plot(rec, "figures/")     # PNGs: score, α per police, messages, decisions

Tables (pyarrow, one per channel; ``kind`` is dropped where the channel holds a single kind):

* ``decisions`` (``/decision``): ``time, cycle, agent, police_index, chosen_path, value, alpha,
  candidates, features, values, reason`` as recorded (lists stay list columns), plus flattened
  ``alpha_<feature>`` (the α used) and ``chosen_<feature>`` (the chosen path's c_i, null when the
  chosen path is not among the candidates) for the eight ``FEATURE_NAMES``, and ``n_candidates``.
* ``coefficients`` (``/coefficients``): as recorded plus ``alpha_before_<feature>``,
  ``alpha_after_<feature>`` and one ``signal_<key>`` column per learning signal (e.g.
  ``signal_reward``); ``signals`` itself is kept as JSON text. Empty, with its columns, when the
  police did not learn.
* ``score`` (``/score``), ``messages`` (``/messages``): as recorded.
* ``events`` (``/events``): every other kind, ``kind`` says which; columns are the union of the
  kinds' fields (null where a kind lacks one); a field that is a string in one kind and an object
  in another (``detail``) holds the object as JSON text.
* ``log`` (``/log``, foxglove.Log): ``log_time_ns, time, level, level_name, message, name,
  file, line`` (``time`` in simulated seconds).

Column types come from the channel JSON Schemas (``record.schemas``), so an empty table still
has its typed columns; fields a schema does not know are inferred.

``metadata`` is the ``rescue_des`` metadata record with numbers parsed (``seed``, ``cycles``,
``police``, ...) and ``scenario_json`` parsed into ``scenario_config``; ``end`` the
``rescue_des.end`` record (None when missing).

``partial`` is True when the file is cut short (no footer, or a damaged record), has no
``rescue_des.end`` metadata record, or that record says the run did not complete; then
``last_cycle`` says how far the recording goes.

``summarize`` and ``plot`` also take the path of a recording (they load it). Bad input is one
line: ``load`` raises ``RecordingError`` naming the file and, for a message of the wrong shape,
the channel, the message's index in it (from 0), the field and what was expected (see
``checks``: every message a JSON object, each field of its schema's type, the fields the summary
reads present), or the metadata key; ``plot`` raises ``OutputError`` when its folder is a file;
an argument of the wrong type is a ``TypeError`` saying what is expected.
"""

from rescue_des.analysis.plots import plot
from rescue_des.analysis.recording import MCAP_MAGIC, Recording, load
from rescue_des.analysis.report import main
from rescue_des.analysis.summary import summarize

__all__ = ["MCAP_MAGIC", "Recording", "load", "main", "plot", "summarize"]
