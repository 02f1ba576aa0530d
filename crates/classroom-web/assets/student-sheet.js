// student-sheet: to be written.
