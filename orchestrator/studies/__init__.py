"""Several runs answering one question, each a library call: compare, convergence, bench, and
recording a run or comparison whatever ends it.
"""
