"""Numerical studies (issue 7): convergence to zero spacing, speed against accuracy,
where the methods fail. Each study writes a results folder (CSV, JSON, PNG and a
section.html fragment the report picks up from the campaign folder's studies/)."""
