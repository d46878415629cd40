"""The sensor's readout time measured from the footage: the row time that makes every band of rows agree
(estimate), and that measurement run over a file (measure)."""
