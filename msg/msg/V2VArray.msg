# All V2V reports received in one step.
std_msgs/Header header            # stamp = time of the step the reports belong to
V2VReport[] reports
