"""Pictures of flights and benchmarks: ``companion report`` and ``companion bench --out``.

- ``log_data.load_flight(path)``: a flight log read into arrays (``LogFormatError``
  names the file and line of a corrupt record; a log cut short still loads).
- ``flight_report.render_flight_report(flight, out_png)`` / ``build_flight_figure``:
  the flight's picture (the paper's Figs. 9–11).
- ``html_report.write_html_report(flight, out_html)`` / ``png_bytes(flight)``: one
  self-contained page with the picture and the summary table.
- ``bench_plots.write_bench_outputs(rows, out_dir, note=None)``: box plots (Figs. 3–4)
  and the table as Markdown and CSV.
- helpers: ``credible`` (regions from a map), ``snapshots`` (which maps to show),
  ``summary_rows`` (the text block), ``palette`` (colour-blind-safe colours).

matplotlib is used through bare ``Figure`` objects on the Agg canvas, never pyplot.
"""
