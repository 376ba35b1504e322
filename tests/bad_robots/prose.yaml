This is not a robot description. It is a note about the 4RPR
machine in the lab, written in plain English and saved with the wrong
file extension by mistake
