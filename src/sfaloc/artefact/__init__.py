"""The artefact around the science: running notebooks with a profile, figures and tables,
the HTML report and the student copies.
"""
