"""Files and folders on disk: atomic writes, output folders written as a whole, temporary folders
(and those dead processes left).
"""
