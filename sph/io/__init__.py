"""Input and output: case files validated and converted to SI on load (:mod:`~sph.io.case`,
:mod:`~sph.io.units`), and results written to HDF5 and VTK as a run goes (:mod:`~sph.io.results`)."""
