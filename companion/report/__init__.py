"""Pictures of flights and benchmarks: ``companion report`` and ``companion bench --out``.

- ``load_flight(path)``: a flight log read into arrays (``LogFormatError`` names the line).
- ``render_flight_report(flight, out_png)``: the flight's PNG (Figs. 9–11 of the paper).
- ``write_html_report(flight, out_html)``: one self-contained page with the PNG and table.
- ``write_bench_outputs(rows, out_dir)``: box plots (Figs. 3–4) and the table (MD, CSV).

matplotlib is imported only inside these modules, with the Agg canvas, never pyplot.
"""
